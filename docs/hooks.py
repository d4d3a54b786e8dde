"""mkdocs hooks: the pages that live outside ``docs/`` join the site, and links between them
and the manual are rewritten from repository paths to site paths.

The repository keeps each page where a reader of the repository looks for it: the front
page in ``README.md``, the published results beside their data in ``results/``. The site
serves ``README.md`` as its home page (``index.md``) and ``results/README.md``,
``results/report.md`` and the report's figures under ``results/``. A relative link is
written for the repository (``docs/usage.md`` from the README, ``../README.md`` from a
page of the manual); each page's links are resolved to a repository path, mapped to the
site's path of that file and made relative to the page again, so that ``mkdocs build
--strict`` checks them as it checks any link of the manual.
"""

from __future__ import annotations

import posixpath
import re
from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parent.parent
# Repository files outside docs/ that the site serves, by their path in the repository.
OUTSIDE = ("README.md", "results/README.md", "results/report.md")
FIGURES = ("results/plots/*.png", "results/plots/*.svg")
LINK = re.compile(r"(\]\()([^)\s#]*)(#[^)\s]*)?(\s+\"[^\"]*\")?\)")
FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", flags=re.S | re.M)


def site_path(repo_path: str) -> str:
    """Where a repository file is in the site's sources (``docs/`` is their root)."""
    if repo_path == "README.md":
        return "index.md"
    return repo_path.removeprefix("docs/")


def repo_path(site_uri: str) -> str:
    """Inverse of ``site_path`` for the site's pages."""
    if site_uri == "index.md":
        return "README.md"
    return site_uri if site_uri.startswith("results/") else f"docs/{site_uri}"


def on_files(files: Files, config: Any) -> Files:
    """Add the pages and figures that live outside ``docs/``."""
    paths = list(OUTSIDE)
    for pattern in FIGURES:
        paths += sorted(p.relative_to(ROOT).as_posix() for p in ROOT.glob(pattern))
    for path in paths:
        files.append(File.generated(config, site_path(path), abs_src_path=str(ROOT / path)))
    return files


def rewrite_links(markdown: str, page_uri: str) -> str:
    """``markdown`` of the page at ``page_uri`` with its repository links made site links
    (code blocks untouched)."""
    here = posixpath.dirname(repo_path(page_uri))
    site_here = posixpath.dirname(page_uri)

    def rewrite(match: re.Match[str]) -> str:
        target = match.group(2)
        if not target or re.match(r"[a-z]+:", target) or target.startswith("/"):
            return match.group(0)
        in_repo = posixpath.normpath(posixpath.join(here, target))
        new = posixpath.relpath(site_path(in_repo), site_here or ".")
        return f"{match.group(1)}{new}{match.group(3) or ''}{match.group(4) or ''})"

    pieces, last = [], 0
    for fence in FENCE.finditer(markdown):
        pieces += [LINK.sub(rewrite, markdown[last : fence.start()]), fence.group(0)]
        last = fence.end()
    pieces.append(LINK.sub(rewrite, markdown[last:]))
    return "".join(pieces)


def on_page_markdown(markdown: str, page: Any, config: Any, files: Files) -> str:
    """Rewrite the page's links from repository paths to site paths."""
    return rewrite_links(markdown, page.file.src_uri)

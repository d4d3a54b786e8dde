"""``report.html``: the Markdown report as one self-contained web page.

Every figure of the report (its PNGs, and the SVGs it links) is inlined as a ``data:`` URI,
and the videos found under the sweep folder (``hfbench watch --compare`` writes MP4s) are
embedded the same way, so the one file can be mailed or attached to a review. The page
references no other file: a figure the folder lacks becomes a line of text.

The report's Markdown carries strings from run files (scenario, commits, package versions,
CPU names), and run files are not trusted (``SECURITY.md``). So the Markdown is rendered with
raw HTML disabled (markdown-it-py escapes it as text), and an image or link survives only
where it names a figure file the report draws, inside ``DIR/plots/`` once symlinks are
resolved (``report_file``); any other link or image (another file, an absolute path, a URL)
is shown as its text, never followed, fetched or inlined.
"""

from __future__ import annotations

import base64
import html
import mimetypes
from pathlib import Path
from urllib.parse import unquote

from markdown_it import MarkdownIt
from markdown_it.token import Token

from hfbench.analysis.plots import PLOTS_FOLDER
from hfbench.scenarios.common.atomic_file import atomic_open

HTML_FILE = "report.html"
VIDEO_SUFFIXES = (".mp4", ".webm")
MAX_VIDEO_BYTES = 200 * 2**20  # [bytes] larger videos are named, not embedded
FIGURE_SUFFIXES = (".png", ".svg")  # what the report draws into DIR/plots/

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.45; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.92em; }
th, td { border: 1px solid #bbb; padding: 0.3em 0.6em; text-align: left; }
th { background: #eef2f7; }
tr:nth-child(even) td { background: #fafafa; }
img, video { max-width: 100%; height: auto; display: block; margin: 0.5em 0; }
code, pre { background: #f4f4f4; }
pre { padding: 0.6em; overflow-x: auto; }
"""


def data_uri(path: Path) -> str:
    """The file as a ``data:`` URI (base64), typed by its suffix."""
    mime = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
    if path.suffix == ".svg":
        mime = "image/svg+xml"
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def report_file(folder: Path, target: str) -> Path | None:
    """The figure file a link or image of the report names, or None.

    Only a relative target that resolves (symlinks followed) to an existing PNG or SVG
    inside ``folder/plots/`` counts: the figures the report draws. Absolute paths, URLs,
    ``..`` out of the folder and links planted in run-file strings to other files do not.
    """
    target = unquote(target)  # markdown-it percent-encodes link targets
    if not target or ":" in target or target.startswith(("#", "/", "\\")) or "\0" in target:
        return None
    plots = (folder / PLOTS_FOLDER).resolve()
    try:
        path = (folder / target).resolve()
    except (OSError, RuntimeError):  # a symlink loop
        return None
    if not path.is_relative_to(plots) or path.suffix.lower() not in FIGURE_SUFFIXES:
        return None
    return path if path.is_file() else None


def _as_text(token: Token, text: str) -> None:
    """Turn an inline token into plain text (escaped by the renderer)."""
    token.type, token.tag, token.nesting, token.attrs = "text", "", 0, {}
    token.content, token.children = text, None


def _inline_files(folder: Path, children: list[Token]) -> None:
    """Inline the report's figures; every other image or link becomes its text."""
    dropped: list[bool] = []  # per open link: whether it was dropped
    for child in children:
        if child.type == "image":
            source = str(child.attrGet("src") or "")
            path = report_file(folder, source)
            if path is None:
                _as_text(child, f"[figure not in this folder: {unquote(source)}]")
            else:
                child.attrSet("src", data_uri(path))
        elif child.type == "link_open":
            href = str(child.attrGet("href") or "")
            path = report_file(folder, href)
            if path is not None:
                child.attrSet("href", data_uri(path))
                child.attrSet("download", path.name)
            elif not (href.startswith("#") and len(href) > 1):
                _as_text(child, "")
            dropped.append(child.type == "text")
        elif child.type == "link_close" and dropped and dropped.pop():
            _as_text(child, "")


def render_html(folder: Path, markdown_text: str, title: str) -> str:
    """The page: the report's Markdown rendered with its local files inlined.

    Args:
        folder: The sweep folder the report's links are relative to.
        markdown_text: The content of ``report.md``.
        title: The page title.

    Returns:
        A complete HTML document that references no other file.
    """
    # html=False: raw HTML in the Markdown (a run file's string, say) is escaped as text.
    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    tokens = md.parse(markdown_text)
    for token in tokens:
        if token.children:
            _inline_files(folder, token.children)
    body = md.renderer.render(tokens, md.options, {})
    videos = _videos(folder)
    return (
        "<!DOCTYPE html>\n<html lang='en'>\n<head>\n<meta charset='utf-8'>\n"
        f"<title>{html.escape(title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n"
        f"{body}{videos}</body>\n</html>\n"
    )


def _videos(folder: Path) -> str:
    """An HTML section embedding every video under the folder (sorted by path), or ""."""
    inside = folder.resolve()
    paths = sorted(
        p
        for p in folder.rglob("*")
        if p.suffix.lower() in VIDEO_SUFFIXES and p.is_file() and p.resolve().is_relative_to(inside)
    )
    if not paths:
        return ""
    parts = ["<h2>Videos</h2>\n"]
    for path in paths:
        name = html.escape(path.relative_to(folder).as_posix())
        if path.stat().st_size > MAX_VIDEO_BYTES:
            parts.append(f"<p>{name}: too large to embed ({path.stat().st_size} bytes)</p>\n")
            continue
        parts.append(
            f"<h3>{name}</h3>\n<video controls preload='metadata' src='{data_uri(path)}'></video>\n"
        )
    return "".join(parts)


def write_html(folder: Path, markdown_text: str, title: str) -> Path:
    """Write ``folder/report.html`` atomically (a new temp file, then rename: a planted link
    at either name is replaced, never written through); returns its path."""
    path = folder / HTML_FILE
    with atomic_open(path, "wb") as f:
        f.write(render_html(folder, markdown_text, title).encode("utf-8"))
    return path

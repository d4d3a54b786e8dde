"""``report.html``: the Markdown report as one self-contained web page.

Every local image and linked file of the report (PNG figures, their SVGs) is inlined as a
``data:`` URI, and the videos found under the sweep folder (``hfbench watch --compare`` writes
MP4s) are embedded the same way, so the one file can be mailed or attached to a review.
"""

from __future__ import annotations

import base64
import html
import mimetypes
from pathlib import Path

from markdown_it import MarkdownIt

HTML_FILE = "report.html"
VIDEO_SUFFIXES = (".mp4", ".webm")
MAX_VIDEO_BYTES = 200 * 2**20  # [bytes] larger videos are linked by name, not embedded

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


def _local(folder: Path, target: str) -> Path | None:
    """The file a relative link of the report names, or None (absolute, remote or missing)."""
    if not target or ":" in target or target.startswith(("#", "/")):
        return None
    path = folder / target
    return path if path.is_file() else None


def render_html(folder: Path, markdown_text: str, title: str) -> str:
    """The page: the report's Markdown rendered with its local files inlined.

    Args:
        folder: The sweep folder the report's links are relative to.
        markdown_text: The content of ``report.md``.
        title: The page title.

    Returns:
        A complete HTML document that references no other file.
    """
    md = MarkdownIt("commonmark").enable("table")
    tokens = md.parse(markdown_text)
    for token in tokens:
        for child in token.children or []:
            if child.type == "image":
                path = _local(folder, str(child.attrGet("src") or ""))
                if path is not None:
                    child.attrSet("src", data_uri(path))
            elif child.type == "link_open":
                path = _local(folder, str(child.attrGet("href") or ""))
                if path is not None:
                    child.attrSet("href", data_uri(path))
                    child.attrSet("download", path.name)
    body = md.renderer.render(tokens, md.options, {})
    videos = _videos(folder)
    return (
        "<!DOCTYPE html>\n<html lang='en'>\n<head>\n<meta charset='utf-8'>\n"
        f"<title>{html.escape(title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n"
        f"{body}{videos}</body>\n</html>\n"
    )


def _videos(folder: Path) -> str:
    """An HTML section embedding every video under the folder (sorted by path), or ""."""
    paths = sorted(
        p for p in folder.rglob("*") if p.suffix.lower() in VIDEO_SUFFIXES and p.is_file()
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
    """Write ``folder/report.html`` atomically (temp file, then rename); returns its path."""
    path = folder / HTML_FILE
    temp = path.with_name(path.name + ".partial")
    temp.write_text(render_html(folder, markdown_text, title), encoding="utf-8")
    temp.replace(path)
    return path

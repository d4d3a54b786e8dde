"""``hfbench report DIR --html`` on run files whose strings carry markup and links: the page
holds none of it as markup, follows no link out of the folder and embeds no outside file."""

from __future__ import annotations

import base64
import json
import shutil
from html.parser import HTMLParser
from pathlib import Path

import pytest

from hfbench.cli.entry import main
from hfbench.report.html_page import render_html

SECRET = b"TOP-SECRET-29 outside the results folder\n"
# The elements the report writes itself; anything else in the page came from a file.
OWN_TAGS = {
    *("html", "head", "meta", "title", "style", "body", "p", "a", "img", "video", "br", "hr"),
    *("h1", "h2", "h3", "h4", "h5", "h6", "ul", "ol", "li", "strong", "em", "code", "pre"),
    *("table", "thead", "tbody", "tr", "th", "td", "blockquote"),
}


class _Tags(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))


def _tags(page: str) -> list[tuple[str, dict[str, str | None]]]:
    parser = _Tags()
    parser.feed(page)
    return parser.tags


@pytest.fixture
def hostile(tiny_sweep: Path, tmp_path: Path) -> Path:
    """The tiny sweep's run files with hostile strings, a secret file beside the folder and
    a symlink in plots/ pointing at it."""
    folder = tmp_path / "shared-results"
    shutil.copytree(tiny_sweep / "runs", folder / "runs")
    (tmp_path / "secret.svg").write_bytes(SECRET)
    (tmp_path / "secret.png").write_bytes(SECRET)
    (folder / "plots").mkdir()
    (folder / "plots" / "evil.svg").symlink_to(tmp_path / "secret.svg")
    for path in (folder / "runs").glob("*.json"):
        document = json.loads(path.read_text())
        document["versions"]["torch"] = "<script>alert('versions')</script>"
        document["machine"]["cpu"] = "<svg onload=alert('cpu')>"
        document["machine"]["python"] = '<img src=x onerror="alert(1)">'
        document["git_commit"] = (
            "[host](../secret.svg) ![secret](../secret.png) ![abs](/etc/hostname) "
            "[link](plots/evil.svg) <http://tracker.example/x> [js](javascript:alert(1))"
        )
        path.write_text(json.dumps(document))
    return folder


def test_hostile_run_file_strings_are_text_in_the_page(hostile, capsys):
    assert main(["report", str(hostile), "--html"]) == 0
    page = (hostile / "report.html").read_text()
    for tag, attrs in _tags(page):
        assert tag in OWN_TAGS, tag
        assert not any(name.startswith("on") for name in attrs), (tag, attrs)
        for name in ("src", "href"):
            if name in attrs:
                assert str(attrs[name]).startswith(("data:image/", "data:video/", "#")), attrs
    assert "&lt;script&gt;" in page and "&lt;svg onload" in page  # shown, as text
    assert "<script" not in page.lower() and "<svg" not in page.lower()
    secret = base64.b64encode(SECRET).decode()
    assert SECRET.decode().strip() not in page and secret not in page
    assert "tracker.example" not in " ".join(str(a) for _, a in _tags(page))
    assert "/etc/hostname" not in "".join(str(a.get("src")) for _, a in _tags(page))
    markdown = (hostile / "report.md").read_text()
    assert "\\<script\\>" in markdown and "\\[host\\]" in markdown  # escaped in report.md too


@pytest.mark.parametrize(
    "target",
    ["../secret.png", "/etc/hostname", "plots/../../secret.png", "plots/evil.svg", "x.png"],
)
def test_only_figures_inside_plots_are_inlined(tmp_path, target):
    folder = tmp_path / "results"
    (folder / "plots").mkdir(parents=True)
    (tmp_path / "secret.png").write_bytes(SECRET)
    (folder / "x.png").write_bytes(SECRET)  # inside the folder but not a figure of plots/
    (folder / "plots" / "evil.svg").symlink_to(tmp_path / "secret.png")
    (folder / "plots" / "own.png").write_bytes(b"\x89PNG own figure")
    page = render_html(folder, f"![a]({target}) [b]({target}) ![own](plots/own.png)\n", "t")
    images = [a["src"] for tag, a in _tags(page) if tag == "img"]
    assert images == ["data:image/png;base64," + base64.b64encode(b"\x89PNG own figure").decode()]
    assert not [a for tag, a in _tags(page) if tag == "a"]
    assert base64.b64encode(SECRET).decode() not in page


def test_a_figure_the_folder_lacks_is_named_not_referenced(tmp_path):
    page = render_html(tmp_path, "![bins](plots/open_question_bins.png)\n", "t")
    assert "<img" not in page and "open_question_bins.png" in page

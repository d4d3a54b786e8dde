"""``report.md`` of run files (or of a published leaderboard) whose scenario names carry
markup: read as Markdown with raw HTML allowed (as a code host renders it), the report holds
none of it as a link, HTML, a code block's end or an extra table cell."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from markdown_it import MarkdownIt

from hfbench.analysis.markdown_text import code_block, md_text
from hfbench.cli.entry import main

HOSTILE = "[x](http://evil.example) | <b>bold</b> `code` *em*"
BREAKOUT = "y\n```\n<script>alert(1)</script>\n````"


def _hostile_folder(tiny_sweep: Path, tmp_path: Path, scenario: str) -> Path:
    folder = tmp_path / "shared-results"
    shutil.copytree(tiny_sweep / "runs", folder / "runs")
    for path in (folder / "runs").glob("*.json"):
        document = json.loads(path.read_text())
        document["scenario"] = document["config"]["scenario"] = scenario
        path.write_text(json.dumps(document))
    return folder


def _markup(text: str) -> list[tuple[str, str]]:
    """(token type, detail) of everything in ``text`` a renderer would turn into markup not
    the report's own: links other than its figures, raw HTML, code spans or blocks."""
    found = []
    for token in MarkdownIt("commonmark", {"html": True}).enable("table").parse(text):
        if token.type in ("html_block",):
            found.append((token.type, token.content))
        for child in token.children or []:
            if child.type == "html_inline":
                found.append((child.type, child.content))
            if child.type in ("link_open", "image"):
                target = str(child.attrs.get("href") or child.attrs.get("src"))
                if not target.startswith("plots/"):
                    found.append((child.type, target))
            if child.type == "code_inline" and "evil" in child.content:
                found.append((child.type, child.content))
    return found


def test_hostile_scenario_names_are_text_in_report_md(tiny_sweep, tmp_path):
    folder = _hostile_folder(tiny_sweep, tmp_path, HOSTILE)
    assert main(["report", str(folder)]) == 0
    text = (folder / "report.md").read_text()
    assert _markup(text) == []
    assert md_text(HOSTILE) in text  # shown, escaped, whole: no pipe split it
    rendered = MarkdownIt("commonmark").enable("table").render(text)
    assert "[x](http://evil.example) | &lt;b&gt;bold&lt;/b&gt; `code` *em*" in rendered


def test_a_scenario_name_cannot_close_the_regenerate_block(tiny_sweep, tmp_path):
    folder = _hostile_folder(tiny_sweep, tmp_path, BREAKOUT)
    assert main(["report", str(folder)]) == 0
    text = (folder / "report.md").read_text()
    assert _markup(text) == []
    tokens = MarkdownIt("commonmark", {"html": True}).parse(text)
    (block,) = [t for t in tokens if t.type == "fence" and "hfbench run" in t.content]
    assert "<script>alert(1)</script>" in block.content and "hfbench report" in block.content


def test_a_published_leaderboards_names_are_text_too(tiny_sweep, tmp_path):
    folder = tmp_path / "published"
    folder.mkdir()
    document = json.loads((tiny_sweep / "leaderboard.json").read_text())
    for entry in document["entries"]:
        entry["scenario"] = HOSTILE
    for comparison in document.get("encodings") or []:
        comparison["scenario"] = HOSTILE
    (folder / "leaderboard.json").write_text(json.dumps(document))
    assert main(["report", str(folder)]) == 0
    assert _markup((folder / "report.md").read_text()) == []


def test_code_block_fences_outlast_any_backtick_run() -> None:
    assert code_block(["a"], "sh") == ["```sh", "a", "```"]
    assert code_block(["````", "b"]) == ["`````", "````", "b", "`````"]


def test_hostile_names_are_text_in_the_leaderboards_console_and_markdown_tables(
    tiny_sweep, tmp_path, capsys
):
    folder = _hostile_folder(tiny_sweep, tmp_path, "[link=http://evil.example]x[/link] [/]")
    assert main(["leaderboard", str(folder)]) == 0  # rich read it as markup, and raised
    assert "[link=http" in capsys.readouterr().out  # as text (rich would have hidden it)
    assert main(["leaderboard", str(folder), "--format", "markdown"]) == 0
    assert _markup(capsys.readouterr().out) == []

"""Strings from run and leaderboard files as Markdown that renders as that text.

Run files and a published ``leaderboard.json`` may come from someone else (``SECURITY.md``):
a scenario name (a user network's file stem, or anything a crafted file holds) must not
become a link, raw HTML, a code span or a table cell of ``report.md``.
"""

from __future__ import annotations

import re

MARKDOWN_SPECIALS = "\\`*_[]<>|"  # what could start a link, raw HTML, a code span or a cell


def md_text(value: object) -> str:
    """``value`` as one line of Markdown text: whitespace runs (newlines too) become one
    space and the characters of ``MARKDOWN_SPECIALS`` are backslash-escaped, but for an
    underscore between two letters or digits (``curvy_loop``), which CommonMark never reads
    as emphasis."""
    text = " ".join(str(value).split())
    out = []
    for i, c in enumerate(text):
        inside_word = (
            c == "_" and 0 < i < len(text) - 1 and _word(text[i - 1]) and _word(text[i + 1])
        )
        out.append(f"\\{c}" if c in MARKDOWN_SPECIALS and not inside_word else c)
    return "".join(out)


def _word(c: str) -> bool:
    return c.isascii() and c.isalnum()


def code_block(lines: list[str], info: str = "") -> list[str]:
    """``lines`` as a fenced code block whose fence no line can close: one backtick longer
    than the longest run of backticks in them, at least three (CommonMark)."""
    longest = max((len(run) for line in lines for run in re.findall(r"`+", line)), default=0)
    fence = "`" * max(3, longest + 1)
    return [fence + info, *lines, fence]

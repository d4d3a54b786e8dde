"""``hfbench report --html``: one self-contained page, checked in a real browser.

The browser check needs Debian's ``chromium`` (``.ci/run`` installs it). In CI (``CI=true``,
as ``.ci/run`` runs) a missing browser fails the test, so CI cannot pass with the check
silently skipped; elsewhere it is skipped with the reason (a fresh clone's test command
passes without it), and ``HFBENCH_SKIP_BROWSER=1`` skips it on purpose everywhere.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest
from matplotlib import image

from hfbench.cli.entry import main

WINDOW = (1280, 6000)  # [px] headless window: the tables and the first figures
CHROMIUM_SECONDS = 180  # [s] start-up under load included


@pytest.fixture
def html_sweep(tiny_sweep, tmp_path) -> Path:
    """The tiny sweep with a small video where ``watch --compare`` would leave one."""
    folder = tmp_path / "sweep"
    shutil.copytree(tiny_sweep / "runs", folder / "runs")
    (folder / "videos").mkdir()
    path = folder / "videos" / "compare.mp4"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10.0, (96, 64))
    for i in range(10):
        writer.write(np.full((64, 96, 3), (40 * i) % 255, dtype=np.uint8))
    writer.release()
    assert path.stat().st_size > 0
    return folder


def test_html_report_is_self_contained(html_sweep, capsys):
    assert main(["report", str(html_sweep), "--html"]) == 0
    printed = capsys.readouterr().out.split()
    page = html_sweep / "report.html"
    assert printed == [str(html_sweep / "report.md"), str(page)]
    text = page.read_text()
    assert text.count("<table>") >= 3
    assert len(re.findall(r"<img src=\"data:image/png;base64,", text)) == 3
    assert "<video controls" in text and "data:video/mp4;base64," in text
    # No reference to another file: every src and href is inline data or an anchor.
    for target in re.findall(r"(?:src|href)=\"([^\"]*)\"", text):
        assert target.startswith(("data:", "#", "http")), target


def _chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    if os.environ.get("HFBENCH_SKIP_BROWSER") == "1":
        pytest.skip("HFBENCH_SKIP_BROWSER=1: no browser check")
    if os.environ.get("CI", "").lower() in ("true", "1"):
        pytest.fail("CI=true and chromium is not installed (apt-get install chromium)")
    pytest.skip("chromium is not installed: the browser check runs in CI (CI=true fails "
                "without it); apt-get install chromium to run it here")  # fmt: skip


def _run_chromium(browser: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
         "--disable-dev-shm-usage", "--no-first-run", *args],
        capture_output=True, text=True, timeout=CHROMIUM_SECONDS, check=False,
    )  # fmt: skip


def test_chromium_renders_tables_and_figures(html_sweep, tmp_path):
    browser = _chromium()
    assert main(["report", str(html_sweep), "--html"]) == 0
    url = (html_sweep / "report.html").resolve().as_uri()
    dom = _run_chromium(browser, "--dump-dom", url)
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert "<table>" in dom.stdout and "<td>oracle-discrete</td>" in dom.stdout
    assert dom.stdout.count('src="data:image/png;base64,') == 3
    shot = tmp_path / "shot.png"
    result = _run_chromium(
        browser, f"--screenshot={shot}", f"--window-size={WINDOW[0]},{WINDOW[1]}", url
    )
    assert result.returncode == 0 and shot.is_file(), result.stderr[-2000:]
    pixels = image.imread(shot)[..., :3]  # (height, width, 3) in [0, 1]
    assert pixels.shape[:2] == (WINDOW[1], WINDOW[0])
    ink = (pixels < 0.9).any(axis=2)
    assert ink.mean() > 0.02  # text, table borders and figures, not a blank page
    # The figures' coloured lines and bars: table text and borders are grey.
    colour = pixels.max(axis=2) - pixels.min(axis=2) > 0.3
    assert colour.sum() > 2000
    # Tables: the header cells' tinted background (#eef2f7) appears in rows of the page.
    header = np.all(np.abs(pixels - np.array([0xEE, 0xF2, 0xF7]) / 255) < 0.02, axis=2)
    assert header.sum() > 5000

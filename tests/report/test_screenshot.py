"""The report rendered by a real browser (headless Chromium): a non-empty page of the height its content needs."""
from __future__ import annotations

import re
import struct
import subprocess

import base64

import numpy as np
import pytest

from cdpm_plan.report import build_report

from helpers.browser import INSTALL_HINT, find_chromium, run_chromium

WIDTH = 1280
MAIN_CONTENT_PX = 1150 - 2 * 32        # main: max-width 1150px, padding 2rem (16 px) each side (report/html.py CSS)
MEASURE = ("<script>window.addEventListener('load',function(){document.body.setAttribute('data-height',"
           "String(document.documentElement.scrollHeight))})</script>")


def _figure_heights(html: str) -> list[float]:
    """Displayed heights (px) of the embedded PNG figures: natural size scaled to the content width, + border."""
    out = []
    for data in re.findall(r'src="data:image/png;base64,([^"]+)"', html):
        head = base64.b64decode(data[:64])
        w, h = struct.unpack(">II", head[16:24])            # IHDR width, height
        out.append(h * min(1.0, MAIN_CONTENT_PX / w) + 2)
    return out


@pytest.mark.slow
def test_report_renders_in_chromium_to_a_full_page(static_dir, tmp_path):
    exe = find_chromium()
    if exe is None:
        pytest.skip(INSTALL_HINT)
    import matplotlib.image as mpimg

    page = build_report(static_dir, output=tmp_path / "report.html")
    html = page.read_text(encoding="utf-8")
    figures = _figure_heights(html)
    assert len(figures) >= 4

    # the height the browser lays the page out at, from the DOM of a copy that reports it after loading
    probe = tmp_path / "probe.html"
    probe.write_text(html.replace("</body>", MEASURE + "</body>"), encoding="utf-8")
    try:
        dom = run_chromium(exe, tmp_path / "profile-a", [f"--window-size={WIDTH},1000", "--virtual-time-budget=10000",
                                                         "--dump-dom", probe.as_uri()])
    except subprocess.TimeoutExpired:
        pytest.fail("chromium --dump-dom did not finish within its time limit")
    m = re.search(r'data-height="(\d+)"', dom.stdout.decode("utf-8", "replace"))
    assert m, dom.stderr.decode("utf-8", "replace")[-2000:]
    height = int(m.group(1))
    # at least the figures stacked; at most that plus a generous line height for every row of text
    lines = sum(html.count(t) for t in ("<tr>", "<p", "<h1", "<h2", "<figcaption", "<nav"))
    assert sum(figures) <= height <= sum(figures) + 60 * lines + 400, (height, sum(figures), lines)

    # the real page (no script) in a window taller than the page: content ends where the layout says
    shot = tmp_path / "report.png"
    window = height + 300
    try:
        res = run_chromium(exe, tmp_path / "profile-b", [f"--window-size={WIDTH},{window}",
                                                         f"--screenshot={shot}", page.as_uri()])
    except subprocess.TimeoutExpired:
        pytest.fail("chromium --screenshot did not finish within its time limit")
    assert res.returncode == 0 and shot.is_file(), res.stderr.decode("utf-8", "replace")[-2000:]
    img = mpimg.imread(shot)[..., :3]
    assert img.shape[:2] == (window, WIDTH)
    background = img[-1, 0]                                     # body background below the page
    assert np.allclose(background, 0xfa / 255, atol=2 / 255)
    differs = np.any(np.abs(img - background) > 2 / 255, axis=2)
    rows = np.flatnonzero(differs.any(axis=1))
    assert abs((rows[-1] + 1) - height) <= 2, (rows[-1] + 1, height)     # the white main column ends there
    # non-empty: ink (anything darker than light grey) on most of the page's rows, and many colours
    ink = np.any(img[:height] < 0.75, axis=2)
    assert ink.any(axis=1).mean() > 0.5
    colours = np.unique((img[:height:7, ::7] * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 200

"""The built site opens in a real browser: screenshots of three pages are not blank.

Needs the HTML build (``bash scripts/docs.sh`` builds it and then runs this file) and
headless Chromium (Debian's ``chromium``). Without them the tests skip, unless
``SKPROSPECTIVE_SITE_REQUIRED=1`` (set by ``scripts/docs.sh``, so CI fails instead).
"""

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

HTML = Path(__file__).resolve().parents[2] / "docs" / "_build" / "html"
SHOTS = HTML.parent / "screenshots"
REQUIRED = os.environ.get("SKPROSPECTIVE_SITE_REQUIRED", "") not in ("", "0")

PAGES = {
    "index": "index.html",
    "api": "generated/skprospective.TaskIncrementalRegressor.html",
    "gallery": "auto_examples/getting_started/plot_quickstart.html",
}
#: The quick-start figure, the one the gallery page must show.
FIGURE = "sphx_glr_plot_quickstart_001.png"


def _missing(reason):
    if REQUIRED:
        pytest.fail(reason)
    pytest.skip(reason)


@pytest.fixture(scope="module")
def chromium():
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        _missing("headless Chromium not found (apt-get install -y chromium)")
    return path


@pytest.fixture(scope="module")
def site():
    if not (HTML / "index.html").is_file():
        _missing(f"no built site at {HTML} (run bash scripts/docs.sh)")
    return HTML


def screenshot(chromium, page, png, height=1600):
    """A headless Chromium screenshot of ``page`` (a file) into ``png``."""
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
             "--no-first-run", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", f"--user-data-dir={profile}",
             f"--screenshot={png}", f"--window-size=1280,{height}", page.as_uri()],
            check=True, capture_output=True, timeout=180,
        )
    assert png.is_file(), f"no screenshot of {page}"
    from PIL import Image

    return np.asarray(Image.open(png).convert("RGB"), dtype=float)


def _not_blank(pixels):
    gray = pixels.mean(axis=2)
    non_white = (gray < 235).mean()
    assert gray.std() > 10, f"screenshot is uniform (std {gray.std():.1f})"
    assert non_white > 0.02, f"screenshot is nearly empty ({non_white:.1%} non-white)"
    return non_white


@pytest.mark.parametrize("name", ["index", "api"])
def test_page_renders(site, chromium, name):
    page = site / PAGES[name]
    assert page.is_file()
    SHOTS.mkdir(parents=True, exist_ok=True)
    pixels = screenshot(chromium, page, SHOTS / f"{name}.png")
    _not_blank(pixels)
    html = page.read_text(encoding="utf-8")
    if name == "api":
        assert "partial_fit" in html and "Parameters" in html  # numpydoc-rendered methods


def _figure_pixels(pixels):
    """Pixels of matplotlib's first two default line colours (tab:blue, tab:orange)."""
    colours = np.array([[31, 119, 180], [255, 127, 14]], dtype=float)
    distance = np.abs(pixels[:, :, None, :] - colours[None, None]).max(axis=3)
    return distance.min(axis=2) < 40


def test_gallery_page_shows_its_figure(site, chromium):
    page = site / PAGES["gallery"]
    html = page.read_text(encoding="utf-8")
    assert f'src="../../_images/{FIGURE}"' in html, "the page embeds the example's figure"
    assert (site / "_images" / FIGURE).is_file()
    SHOTS.mkdir(parents=True, exist_ok=True)
    # Tall enough that the figure, after the code cells, is inside the screenshot.
    pixels = screenshot(chromium, page, SHOTS / "gallery.png", height=3600)
    _not_blank(pixels)
    lines = _figure_pixels(pixels)
    rows = np.flatnonzero(lines.sum(axis=1) > 5)
    assert rows.size > 50, "no region with the figure's line colours in the screenshot"
    assert lines.sum() > 2000, f"only {lines.sum()} figure-coloured pixels"

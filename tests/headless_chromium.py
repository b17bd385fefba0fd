"""Open a local page in headless Chromium (Debian's ``chromium``): a screenshot, or the DOM
after its scripts ran.  Used by the tests of replay.html and index.html.

Flags: no sandbox (root), no network chatter (background networking, component updates,
sync, first run), a fresh profile per call, and WebGL through SwiftShader on the CPU.  With
Chromium 150 ``--use-gl=swiftshader`` no longer gives a WebGL context ("Could not create a
WebGL context ... GL_RENDERER = Disabled"); ANGLE's SwiftShader backend does, and needs
``--enable-unsafe-swiftshader`` since Chromium 130.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
         "--hide-scrollbars"]


def chromium() -> str:
    """The Chromium binary, or skip the test (``.ci/run`` installs Debian's ``chromium``)."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("headless Chromium not installed (apt-get install chromium; .ci/run does it)")


def _run(page: Path, extra: list[str], timeout: float = 120) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory(prefix="chromium-profile-") as profile:
        return subprocess.run([chromium(), *FLAGS, f"--user-data-dir={profile}", *extra, Path(page).resolve().as_uri()],
                              capture_output=True, text=True, timeout=timeout, check=True)


def screenshot(page: Path, out: Path, size=(1000, 700), budget_ms: int = 1500, wall_fallback_ms: int = 20000) -> np.ndarray:
    """Screenshot of ``page`` after ``budget_ms`` of *virtual* time (scripts, data fetches and
    WebGL frames included), as an (H, W, 3) uint8 array; also saved to ``out``.  Virtual time
    makes it independent of the machine's load: a wall-clock ``--timeout`` took the picture
    before Meshcat had drawn anything on a loaded machine.  But Chromium 156 sometimes never
    returns with a virtual-time budget on a page that plays a Meshcat animation (seen at any
    budget on a loaded machine): after 60 s the picture is taken again after ``wall_fallback_ms``
    of wall-clock time instead."""
    from PIL import Image

    window = f"--window-size={size[0]},{size[1]}"
    try:
        _run(page, [window, f"--virtual-time-budget={budget_ms}", f"--screenshot={out}"], timeout=60)
    except subprocess.TimeoutExpired:
        _run(page, [window, f"--timeout={wall_fallback_ms}", f"--screenshot={out}"], timeout=wall_fallback_ms / 1e3 + 120)
    return np.asarray(Image.open(out).convert("RGB"))


def dump_dom(page: Path, budget_ms: int = 3000) -> str:
    """The page's DOM serialized after its scripts ran (virtual time ``budget_ms``)."""
    return _run(page, [f"--virtual-time-budget={budget_ms}", "--dump-dom"]).stdout


def without_scripts(dom: str) -> str:
    """The DOM text with <script> and <style> elements removed: what the page built, not the
    data it carried."""
    return re.sub(r"<(script|style)\b.*?</\1>", "", dom, flags=re.S | re.I)


def visible_text(dom: str) -> str:
    """The text content of the DOM (tags removed, entities unescaped, whitespace collapsed)."""
    import html

    text = re.sub(r"<[^>]+>", " ", without_scripts(dom))
    return re.sub(r"\s+", " ", html.unescape(text))

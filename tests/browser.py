"""Open a page in Debian's headless Chromium: a screenshot, the images that loaded, the console errors.

Tests that need it skip with a reason where Chromium is missing, but fail when ``CI=true``.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib import image as mpimg

from tests.conftest import service_missing

_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-logging=stderr",
    "--v=0",
]

# Appended to a copy of the page: marks every image as loaded or broken once the page has loaded.
_CHECKER = """<script>
window.addEventListener('load', () => {
  const imgs = Array.from(document.images);
  const ok = imgs.filter(i => i.complete && i.naturalWidth > 0).length;
  document.body.setAttribute('data-images', ok + '/' + imgs.length);
});
</script>"""


@dataclass
class PageCheck:
    screenshot: np.ndarray
    images_loaded: int
    images_total: int
    console_errors: list[str]


def chromium() -> str:
    """Path of Chromium, or skip (fail under CI)."""
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        service_missing("Chromium is not installed (pip cannot carry it; .ci/run installs Debian's chromium)")
    return path


def check_page(page: Path, width: int = 1200, height: int = 2400) -> PageCheck:
    """Load ``page`` in headless Chromium and report what a person would see."""
    exe = chromium()
    with tempfile.TemporaryDirectory() as tmp:
        tmpdir = Path(tmp)
        shot = tmpdir / "shot.png"
        base = [exe, *_FLAGS, f"--user-data-dir={tmpdir / 'profile'}", f"--window-size={width},{height}"]
        run = subprocess.run(
            [*base, f"--screenshot={shot}", page.resolve().as_uri()],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert shot.exists(), run.stderr[-2000:]
        checked = tmpdir / "checked.html"
        checked.write_text(page.read_text(encoding="utf-8").replace("</body>", _CHECKER + "</body>"))
        dom = subprocess.run(
            [*base, "--dump-dom", checked.as_uri()], capture_output=True, text=True, timeout=120
        )
        match = re.search(r'data-images="(\d+)/(\d+)"', dom.stdout)
        assert match, "the page did not finish loading"
        errors = [
            line
            for line in (run.stderr + dom.stderr).splitlines()
            if "CONSOLE" in line and ("Uncaught" in line or "Error" in line)
        ]
        return PageCheck(mpimg.imread(shot), int(match[1]), int(match[2]), errors)

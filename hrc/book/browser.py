"""Headless Chromium (Debian package ``chromium``) for screenshots of exported pages.

Used by the tests to check that an exported meshcat page really draws the scene, and by anyone
who wants a PNG of a book page. WebGL runs on SwiftShader (software), so no GPU is needed.
Every run gets a throw-away profile directory; networking extras are switched off.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist",
    "--hide-scrollbars",
    "--mute-audio",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--disable-default-apps",
    "--no-first-run",
    "--no-default-browser-check",
    "--proxy-server=127.0.0.1:9",                        # nothing may leave the machine: a dead proxy
    "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE localhost, EXCLUDE 127.0.0.1",  # no name off loopback
)
"""Flags that give a working WebGL context in a container without a GPU (checked on Chromium 156)."""


MAX_SIDE = 8192
"""The largest screenshot width or height (pixels)."""


def available() -> bool:
    """``True`` if Debian's Chromium is installed at :data:`CHROMIUM`."""
    return Path(CHROMIUM).is_file()


def screenshot(html_path, png_path, width: int = 1024, height: int = 768, budget_ms: int = 8000,
               timeout: float = 120.0) -> Path:
    """Open ``html_path`` (a local file) in headless Chromium and save a ``width`` x ``height`` PNG.

    ``budget_ms`` is Chromium's virtual time budget: how long the page may run (load textures,
    replay commands, render) before the picture is taken. Raises ``FileNotFoundError`` if Chromium
    is missing and ``RuntimeError`` if it fails or writes no picture.
    """
    for name, v in (("width", width), ("height", height), ("budget_ms", budget_ms)):
        if isinstance(v, bool) or not (isinstance(v, int) and 0 < v <= MAX_SIDE if name != "budget_ms"
                                       else isinstance(v, int) and 0 < v <= 600_000):
            raise ValueError(f"{name} = {v!r} is invalid: must be a positive integer "
                             f"(at most {MAX_SIDE if name != 'budget_ms' else 600_000})")
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not 0 < timeout <= 3600:
        raise ValueError(f"timeout = {timeout!r} is invalid: must be a number of seconds in (0, 3600]")
    for name, v in (("html_path", html_path), ("png_path", png_path)):
        if not isinstance(v, (str, os.PathLike)) or not str(v).strip():
            raise ValueError(f"{name} = {v!r} is invalid: must be a file path")
    if not available():
        raise FileNotFoundError(f"{CHROMIUM} not found: apt-get install chromium (or `make chromium`)")
    html = Path(html_path).resolve()
    if not html.is_file():
        raise FileNotFoundError(f"html_path = {str(html_path)!r} does not exist")
    png = Path(png_path).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    if png.exists():
        png.unlink()
    profile = tempfile.mkdtemp(prefix="hrc-chromium-")
    try:
        cmd = [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", f"--window-size={width},{height}",
               f"--virtual-time-budget={budget_ms}", f"--screenshot={png}", html.as_uri()]
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    finally:
        shutil.rmtree(profile, ignore_errors=True)
    if not png.is_file():
        raise RuntimeError(f"chromium wrote no screenshot (exit {res.returncode}): {res.stderr[-1500:]}")
    return png

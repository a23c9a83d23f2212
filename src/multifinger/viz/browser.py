"""Headless Chromium: screenshots of a page, and how much two screenshots differ.

Uses Debian's ``chromium`` (``scripts/install_chromium.sh`` installs it). The
page is opened from ``file://`` with every host name unresolvable
(``--host-resolver-rules``), so a screenshot that shows the scene also proves
the page needs no network. WebGL runs on SwiftShader (software), so no GPU is
needed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from multifinger.viz._errors import ViewerError

#: Executable names tried in order (``MULTIFINGER_CHROMIUM`` overrides).
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_chromium() -> str | None:
    """The Chromium executable, or None if none is installed."""
    env = os.environ.get("MULTIFINGER_CHROMIUM")
    if env:
        return env if Path(env).exists() or shutil.which(env) else None
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def chromium_command(
    chromium: str,
    url: str,
    png: Path,
    user_data_dir: Path,
    *,
    size: tuple[int, int] = (800, 600),
    virtual_time_ms: int = 10000,
    offline: bool = True,
) -> list[str]:
    """The command line of one headless screenshot."""
    cmd = [
        chromium,
        "--headless",
        "--no-sandbox",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--hide-scrollbars",
        f"--user-data-dir={user_data_dir}",
        f"--window-size={size[0]},{size[1]}",
        f"--virtual-time-budget={virtual_time_ms}",
        f"--screenshot={png}",
    ]
    if offline:  # no host name resolves: any network load would fail
        cmd.append("--host-resolver-rules=MAP * ~NOTFOUND")
    cmd.append(url)
    return cmd


def screenshot(
    page: str | Path,
    png: str | Path,
    *,
    size: tuple[int, int] = (800, 600),
    virtual_time_ms: int = 10000,
    timeout: float = 120.0,
    offline: bool = True,
) -> Path:
    """Open an HTML file in headless Chromium and save a PNG of the window.

    Args:
        page: The HTML file.
        png: The PNG to write.
        size: Window size in pixels.
        virtual_time_ms: Virtual time the page runs before the shot (lets an
            animation play, e.g. to its last frame).
        timeout: Wall-time limit [s].
        offline: Make every host name unresolvable.

    Raises:
        ViewerError: If Chromium is missing, fails, times out or writes no image.
    """
    chromium = find_chromium()
    if chromium is None:
        raise ViewerError(
            "no Chromium found (tried " + ", ".join(CHROMIUM_NAMES) + "): "
            "run scripts/install_chromium.sh or apt-get install chromium"
        )
    page, png = Path(page).resolve(), Path(png).resolve()
    if not page.is_file():
        raise ViewerError(f"{page}: no such page")
    png.parent.mkdir(parents=True, exist_ok=True)
    if png.exists():
        png.unlink()
    with tempfile.TemporaryDirectory(prefix="mf-chromium-") as profile:
        cmd = chromium_command(
            chromium,
            page.as_uri(),
            png,
            Path(profile),
            size=size,
            virtual_time_ms=virtual_time_ms,
            offline=offline,
        )
        try:
            done = subprocess.run(
                cmd, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL
            )
        except subprocess.TimeoutExpired:
            raise ViewerError(f"chromium took more than {timeout:g} s for {page}") from None
    if not png.is_file():
        tail = (done.stderr or "").strip().splitlines()[-3:]
        raise ViewerError(
            f"chromium wrote no screenshot (exit {done.returncode}): {' | '.join(tail)}"
        )
    return png


def page_dom(page: str | Path, *, virtual_time_ms: int = 10000, timeout: float = 120.0) -> str:
    """The page's DOM after its scripts ran for ``virtual_time_ms`` (headless Chromium, offline).

    Raises:
        ViewerError: If Chromium is missing, fails or times out.
    """
    chromium = find_chromium()
    if chromium is None:
        raise ViewerError(
            "no Chromium found (tried " + ", ".join(CHROMIUM_NAMES) + "): "
            "run scripts/install_chromium.sh or apt-get install chromium"
        )
    page = Path(page).resolve()
    if not page.is_file():
        raise ViewerError(f"{page}: no such page")
    with tempfile.TemporaryDirectory(prefix="mf-chromium-") as profile:
        cmd = chromium_command(
            chromium,
            page.as_uri(),
            Path(profile) / "unused.png",
            Path(profile),
            virtual_time_ms=virtual_time_ms,
        )
        cmd = [c if not c.startswith("--screenshot=") else "--dump-dom" for c in cmd]
        try:
            done = subprocess.run(
                cmd, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL
            )
        except subprocess.TimeoutExpired:
            raise ViewerError(f"chromium took more than {timeout:g} s for {page}") from None
    if done.returncode != 0 or "<html" not in done.stdout:
        tail = (done.stderr or "").strip().splitlines()[-3:]
        raise ViewerError(f"chromium gave no DOM (exit {done.returncode}): {' | '.join(tail)}")
    return done.stdout


def load_rgb(png: str | Path) -> np.ndarray:
    """A PNG as an (H, W, 3) uint8 array."""
    from PIL import Image

    with Image.open(png) as im:
        return np.asarray(im.convert("RGB"))


def changed_fraction(
    a: str | Path | np.ndarray,
    b: str | Path | np.ndarray,
    *,
    tolerance: int = 24,
    crop: tuple[float, float, float, float] | None = None,
) -> float:
    """Share of pixels whose colour differs by more than ``tolerance`` (any channel).

    Args:
        a: A PNG path or an RGB array.
        b: The same for the other image (same size).
        tolerance: Per-channel difference that counts as changed (0-255).
        crop: Region ``(left, top, right, bottom)`` as fractions of the image.
    """
    x = load_rgb(a) if not isinstance(a, np.ndarray) else a
    y = load_rgb(b) if not isinstance(b, np.ndarray) else b
    if x.shape != y.shape:
        raise ViewerError(f"images differ in size: {x.shape} vs {y.shape}")
    if crop is not None:
        h, w = x.shape[:2]
        left, top, right, bottom = crop
        sl = (slice(int(top * h), int(bottom * h)), slice(int(left * w), int(right * w)))
        x, y = x[sl], y[sl]
    diff = np.abs(x.astype(np.int16) - y.astype(np.int16)).max(axis=2)
    return float((diff > tolerance).mean())

"""Headless Chromium: screenshots of a page, and how much two screenshots differ.

Uses Debian's ``chromium`` (``scripts/install_chromium.sh`` installs it). The
page is opened from ``file://`` with every host name unresolvable
(``--host-resolver-rules``), so a screenshot that shows the scene also proves
the page needs no network. WebGL runs on SwiftShader (software), so no GPU is
needed.

:func:`screenshot` and :func:`page_dom` start one Chromium per page (its
``--screenshot`` and ``--dump-dom`` modes); :class:`Chromium` keeps one
browser for several pages (its start-up, ~1.5 s, is most of a screenshot's
time), driven over the DevTools protocol on a pipe (standard library only).
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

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


def _chromium_flags(
    user_data_dir: Path, *, size: tuple[int, int] = (800, 600), offline: bool = True
) -> list[str]:
    """The options every headless Chromium of ours starts with."""
    flags = [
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
    ]
    if offline:  # no host name resolves: any network load would fail
        flags.append("--host-resolver-rules=MAP * ~NOTFOUND")
    return flags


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
    return [
        chromium,
        *_chromium_flags(user_data_dir, size=size, offline=offline),
        f"--virtual-time-budget={virtual_time_ms}",
        f"--screenshot={png}",
        url,
    ]


def _require_chromium() -> str:
    chromium = find_chromium()
    if chromium is None:
        raise ViewerError(
            "no Chromium found (tried " + ", ".join(CHROMIUM_NAMES) + "): "
            "run scripts/install_chromium.sh or apt-get install chromium"
        )
    return chromium


def _existing_page(page: str | Path) -> Path:
    page = Path(page).resolve()
    if not page.is_file():
        raise ViewerError(f"{page}: no such page")
    return page


class Chromium:
    """One headless Chromium for several pages: screenshots and DOMs without a start-up each.

    Each page opens in a new tab (nothing carries over from the page before),
    the window ``size``, offline as :func:`screenshot` is; after its load event
    the page runs ``virtual_time_ms`` of virtual time (timers fast-forwarded,
    paused while a fetch is pending: what ``--virtual-time-budget`` gives a
    one-page Chromium), then the shot or the DOM is taken. The browser is
    driven over the DevTools protocol on a pipe (``--remote-debugging-pipe``):
    it has no port, and it quits when this process closes the pipe or dies.

    Use it as a context manager (``with Chromium() as browser: ...``) or call
    :meth:`close`.

    Raises:
        ViewerError: If Chromium is missing, fails to start, crashes, or a
            page takes longer than ``timeout`` seconds.
    """

    def __init__(self, *, offline: bool = True, timeout: float = 120.0) -> None:
        chromium = _require_chromium()
        self.timeout = float(timeout)
        self._profile = tempfile.TemporaryDirectory(prefix="mf-chromium-")
        self._buffer = b""
        self._next_id = 0
        self._events: list[dict[str, Any]] = []
        self._stderr = tempfile.TemporaryFile()
        # Chromium reads commands on its fd 3 and writes replies on its fd 4. The
        # child's ends are first moved above 4 (so that placing them on 3 and 4
        # overwrites neither) and are not inherited themselves (close-on-exec);
        # the fds 3 and 4 that dup2 makes in the child are, and nothing else of
        # ours is (Python's descriptors are non-inheritable).
        to_chrome_r, to_chrome_w = os.pipe()
        from_chrome_r, from_chrome_w = os.pipe()
        child_in = fcntl.fcntl(to_chrome_r, fcntl.F_DUPFD_CLOEXEC, 5)
        child_out = fcntl.fcntl(from_chrome_w, fcntl.F_DUPFD_CLOEXEC, 5)
        os.close(to_chrome_r)
        os.close(from_chrome_w)

        def place_pipe() -> None:  # in the child, before exec: two dup2 calls only
            os.dup2(child_in, 3)
            os.dup2(child_out, 4)

        cmd = [
            chromium,
            *_chromium_flags(Path(self._profile.name), offline=offline),
            "--remote-debugging-pipe",
            "about:blank",
        ]
        try:
            self._proc = subprocess.Popen(
                cmd,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=self._stderr,
                close_fds=False,  # keeps the 3 and 4 made by place_pipe
                preexec_fn=place_pipe,
            )
        except OSError as exc:
            for fd in (child_in, child_out, to_chrome_w, from_chrome_r):
                os.close(fd)
            self._stderr.close()
            self._profile.cleanup()
            raise ViewerError(f"chromium did not start: {exc}") from None
        os.close(child_in)
        os.close(child_out)
        self._write_fd, self._read_fd = to_chrome_w, from_chrome_r
        self._closed = False
        try:
            self._call("Browser.getVersion", deadline=time.monotonic() + self.timeout)
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ protocol
    def _send(self, method: str, params: dict | None, session: str | None) -> int:
        self._next_id += 1
        message: dict[str, Any] = {"id": self._next_id, "method": method, "params": params or {}}
        if session is not None:
            message["sessionId"] = session
        data = json.dumps(message).encode() + b"\0"
        try:
            while data:
                data = data[os.write(self._write_fd, data) :]
        except OSError:
            raise ViewerError(f"chromium is gone ({method})") from None
        return self._next_id

    def _receive(self, deadline: float, what: str) -> dict[str, Any]:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise ViewerError(f"chromium took more than {self.timeout:g} s for {what}")
            ready, _, _ = select.select([self._read_fd], [], [], left)
            if not ready:
                continue
            chunk = os.read(self._read_fd, 1 << 20)
            if not chunk:
                raise ViewerError(
                    f"chromium quit during {what} (exit {self._proc.poll()}): {self._stderr_tail()}"
                )
            self._buffer += chunk
        message, _, self._buffer = self._buffer.partition(b"\0")
        return json.loads(message)

    def _stderr_tail(self) -> str:
        self._stderr.seek(0)
        lines = self._stderr.read().decode(errors="replace").strip().splitlines()
        return " | ".join(lines[-3:])

    def _call(
        self,
        method: str,
        params: dict | None = None,
        session: str | None = None,
        *,
        deadline: float,
        what: str = "",
    ) -> dict[str, Any]:
        if self._closed:
            raise ViewerError("this Chromium is closed")
        wanted = self._send(method, params, session)
        while True:
            message = self._receive(deadline, what or method)
            if message.get("id") == wanted:
                if "error" in message:
                    error = message["error"].get("message", message["error"])
                    raise ViewerError(f"chromium: {method} failed for {what or method}: {error}")
                return message.get("result", {})
            if "method" in message:
                self._events.append(message)

    def _wait_event(self, name: str, session: str, *, deadline: float, what: str) -> None:
        while True:
            for i, event in enumerate(self._events):
                if event.get("method") == name and event.get("sessionId") == session:
                    del self._events[i]
                    return
                if event.get("method") == "Inspector.targetCrashed":
                    raise ViewerError(f"chromium's page crashed on {what}")
            self._events.append(self._receive(deadline, what))

    def _loaded(self, page: Path, size: tuple[int, int], virtual_time_ms: int):
        """Open ``page`` in a new tab, let it load and run; return (tab, session, deadline)."""
        deadline = time.monotonic() + self.timeout
        what = str(page)
        target = self._call(
            "Target.createTarget", {"url": "about:blank"}, deadline=deadline, what=what
        )["targetId"]
        try:
            session = self._call(
                "Target.attachToTarget",
                {"targetId": target, "flatten": True},
                deadline=deadline,
                what=what,
            )["sessionId"]
            self._events.clear()
            self._call("Page.enable", session=session, deadline=deadline, what=what)
            self._call(
                "Emulation.setDeviceMetricsOverride",
                {"width": size[0], "height": size[1], "deviceScaleFactor": 1, "mobile": False},
                session=session,
                deadline=deadline,
                what=what,
            )
            nav = self._call(
                "Page.navigate", {"url": page.as_uri()}, session, deadline=deadline, what=what
            )
            if nav.get("errorText"):
                raise ViewerError(f"chromium could not open {what}: {nav['errorText']}")
            self._wait_event("Page.loadEventFired", session, deadline=deadline, what=what)
            self._call(
                "Emulation.setVirtualTimePolicy",
                {"policy": "pauseIfNetworkFetchesPending", "budget": int(virtual_time_ms)},
                session,
                deadline=deadline,
                what=what,
            )
            self._wait_event(
                "Emulation.virtualTimeBudgetExpired", session, deadline=deadline, what=what
            )
        except BaseException:
            self._close_tab(target)
            raise
        return target, session, deadline

    def _close_tab(self, target: str) -> None:
        if self._closed or self._proc.poll() is not None:
            return
        try:
            self._call(
                "Target.closeTarget",
                {"targetId": target},
                deadline=time.monotonic() + min(self.timeout, 10.0),
            )
        except ViewerError:
            pass

    # ------------------------------------------------------------------ pages
    def screenshot(
        self,
        page: str | Path,
        png: str | Path,
        *,
        size: tuple[int, int] = (800, 600),
        virtual_time_ms: int = 10000,
    ) -> Path:
        """Save a PNG of ``page`` (an HTML file) as the window shows it; return its path."""
        page, png = _existing_page(page), Path(png).resolve()
        png.parent.mkdir(parents=True, exist_ok=True)
        if png.exists():
            png.unlink()
        target, session, deadline = self._loaded(page, size, virtual_time_ms)
        try:
            data = self._call(
                "Page.captureScreenshot",
                {"format": "png"},
                session,
                deadline=deadline,
                what=str(page),
            )["data"]
        finally:
            self._close_tab(target)
        png.write_bytes(base64.b64decode(data))
        return png

    def dom(self, page: str | Path, *, virtual_time_ms: int = 10000) -> str:
        """``page``'s DOM (doctype, ``<html>``) after its scripts ran, as ``--dump-dom`` prints."""
        page = _existing_page(page)
        target, session, deadline = self._loaded(page, (800, 600), virtual_time_ms)
        expression = (
            "(document.doctype ? new XMLSerializer().serializeToString(document.doctype) : '')"
            " + document.documentElement.outerHTML"
        )
        try:
            result = self._call(
                "Runtime.evaluate",
                {"expression": expression, "returnByValue": True},
                session,
                deadline=deadline,
                what=str(page),
            )
        finally:
            self._close_tab(target)
        return str(result.get("result", {}).get("value", ""))

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Quit the browser (killed if it does not quit within 10 s) and remove its profile."""
        if self._closed:
            return
        try:
            if self._proc.poll() is None:
                try:
                    self._send("Browser.close", None, None)
                except ViewerError:
                    pass
        finally:
            self._closed = True
            for fd in (self._write_fd, self._read_fd):
                try:
                    os.close(fd)
                except OSError:
                    pass
            try:
                self._proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._proc.send_signal(signal.SIGKILL)
                self._proc.wait()
            self._stderr.close()
            self._profile.cleanup()

    def __enter__(self) -> Chromium:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:  # a forgotten browser does not outlive its object
        if not getattr(self, "_closed", True):
            self.close()


def screenshot(
    page: str | Path,
    png: str | Path,
    *,
    size: tuple[int, int] = (800, 600),
    virtual_time_ms: int = 10000,
    timeout: float = 120.0,
    offline: bool = True,
    browser: Chromium | None = None,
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
        browser: A running :class:`Chromium` to take it in (its own ``offline``
            and ``timeout`` apply); None: a Chromium of its own, for this page.

    Raises:
        ViewerError: If Chromium is missing, fails, times out or writes no image.
    """
    if browser is not None:
        return browser.screenshot(page, png, size=size, virtual_time_ms=virtual_time_ms)
    chromium = _require_chromium()
    page, png = _existing_page(page), Path(png).resolve()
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


def page_dom(
    page: str | Path,
    *,
    virtual_time_ms: int = 10000,
    timeout: float = 120.0,
    browser: Chromium | None = None,
) -> str:
    """The page's DOM after its scripts ran for ``virtual_time_ms`` (headless Chromium, offline).

    ``browser``: a running :class:`Chromium` to open it in; None: a Chromium
    of its own (``--dump-dom``).

    Raises:
        ViewerError: If Chromium is missing, fails or times out.
    """
    if browser is not None:
        return browser.dom(page, virtual_time_ms=virtual_time_ms)
    chromium = _require_chromium()
    page = _existing_page(page)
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

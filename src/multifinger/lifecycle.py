"""Child processes that die with their parent, and SIGTERM handled like Ctrl-C.

* :func:`die_with_parent` runs in a child (a pool worker's initializer, the
  Meshcat server): on Linux it asks the kernel for a death signal
  (``prctl(PR_SET_PDEATHSIG, SIGKILL)``), and everywhere it starts a watchdog
  thread that exits the process within :data:`WATCHDOG_PERIOD` seconds of
  its parent's death (the portable fallback).
* :func:`sigterm_as_interrupt` turns SIGTERM into ``KeyboardInterrupt`` in the
  main thread, so ``kill PID`` cleans up (saves checkpoints, stops pools and
  servers, prints the resume hint) exactly as Ctrl-C does. The first SIGTERM
  raises once; later ones are ignored while that interruption is handled (a
  second ``KeyboardInterrupt`` in an ``except``/``finally`` clause would
  escape the cleanup and kill the process with a traceback).
* :func:`interrupts_deferred` holds a SIGTERM arriving within a block (a
  commit of output files, the closing of a server) until the block ends.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator

#: Seconds between two checks of the watchdog for the parent's death.
WATCHDOG_PERIOD = 0.5

_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def _set_death_signal(sig: int) -> bool:
    """Ask Linux to send ``sig`` to this process when its parent dies."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


def die_with_parent(parent_pid: int | None = None) -> None:
    """Make this (child) process exit when its parent does.

    Args:
        parent_pid: The process whose death ends this one (default: the
            current parent). It is watched besides the actual parent, for
            start methods where the two differ (a forkserver).
    """
    ppid = os.getppid()
    _set_death_signal(signal.SIGKILL)
    watched = parent_pid if parent_pid is not None else ppid
    if os.getppid() != ppid or not _alive(watched):  # died before the signal was set
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(WATCHDOG_PERIOD)
            if os.getppid() != ppid or not _alive(watched):
                os._exit(1)

    threading.Thread(target=watch, name="multifinger-parent-watchdog", daemon=True).start()


def pool_worker_init(parent_pid: int) -> None:
    """Initializer of multifinger's worker processes.

    The worker dies with ``parent_pid`` and takes SIGTERM's default action
    (a forked worker would otherwise inherit the parent's handler).
    """
    with contextlib.suppress(ValueError, OSError):
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    die_with_parent(parent_pid)


class _SigtermState:
    """What :func:`sigterm_as_interrupt`'s handler does (main thread only)."""

    def __init__(self) -> None:
        self.depth = 0  # nested sigterm_as_interrupt blocks
        self.interrupted = False  # a SIGTERM raised; the block is cleaning up
        self.deferring = 0  # nested interrupts_deferred blocks
        self.pending: int | None = None  # a SIGTERM held by interrupts_deferred


_state = _SigtermState()


def _raise_interrupt(signum: int, frame: object) -> None:
    """The SIGTERM handler: raise ``KeyboardInterrupt`` once, hold it, or ignore it."""
    if _state.interrupted:  # the first one is being handled: do not interrupt its cleanup
        return
    if _state.deferring:
        _state.pending = signum
        return
    _state.interrupted = True
    raise KeyboardInterrupt(f"signal {signum}")


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM raises ``KeyboardInterrupt`` (main thread only).

    Only the first SIGTERM raises; later ones are ignored until the outermost
    block ends, so the handling of the first (``except``/``finally`` clauses,
    pool shutdown, the last message) runs to its end. Blocks nest: an inner
    one keeps the outer one's handler and state. The outermost block restores
    the previous handler when it ends.
    """
    if not _main_thread():
        yield
        return
    if _state.depth:  # nested: the outer block handles SIGTERM
        _state.depth += 1
        try:
            yield
        finally:
            _state.depth -= 1
        return
    try:
        old = signal.signal(signal.SIGTERM, _raise_interrupt)
    except (ValueError, OSError):  # pragma: no cover - no signals here
        yield
        return
    _state.depth, _state.interrupted, _state.pending = 1, False, None
    try:
        yield
    finally:
        _state.interrupted = True  # a SIGTERM from here on is ignored, not raised in here
        try:
            signal.signal(signal.SIGTERM, old)
        finally:
            _state.depth, _state.interrupted, _state.pending = 0, False, None


@contextlib.contextmanager
def interrupts_deferred() -> Iterator[None]:
    """A SIGTERM arriving within the block raises ``KeyboardInterrupt`` at its end.

    For short steps that must not be cut in the middle (renaming a group of
    output files onto their targets, closing a server). Without
    :func:`sigterm_as_interrupt`'s handler in place (or outside the main
    thread) the block changes nothing.
    """
    if not _main_thread():
        yield
        return
    _state.deferring += 1
    try:
        yield
    finally:
        _state.deferring -= 1
        if not _state.deferring and _state.pending is not None:
            signum, _state.pending = _state.pending, None
            _raise_interrupt(signum, None)


def child_command(module: str, *args: str) -> list[str]:
    """The command that runs ``python -m module args`` dying with this process.

    The child runs this file as a script (standard library only, so it starts
    fast and imports nothing of multifinger), which calls
    :func:`die_with_parent` and then runs ``module`` as ``__main__``.
    """
    return [sys.executable, "-u", os.path.abspath(__file__), str(os.getpid()), module, *args]


def _main(argv: list[str]) -> None:
    """``python lifecycle.py PARENT_PID MODULE [ARGS...]``."""
    import runpy

    parent, module, *rest = argv
    die_with_parent(int(parent))
    sys.argv = [module, *rest]
    runpy.run_module(module, run_name="__main__", alter_sys=True)


__all__ = [
    "WATCHDOG_PERIOD",
    "child_command",
    "die_with_parent",
    "interrupts_deferred",
    "pool_worker_init",
    "sigterm_as_interrupt",
]

if __name__ == "__main__":
    sys.path.pop(0)  # this file's folder (multifinger/) must not shadow modules
    _main(sys.argv[1:])

"""Child processes that die with their parent, and Ctrl-C and SIGTERM handled once.

* :func:`die_with_parent` runs in a child (a pool worker's initializer, the
  Meshcat server): on Linux it asks the kernel for a death signal
  (``prctl(PR_SET_PDEATHSIG, SIGKILL)``), and everywhere it starts a watchdog
  thread that exits the process within :data:`WATCHDOG_PERIOD` seconds of
  its parent's death (the portable fallback).
* :func:`sigterm_as_interrupt` makes SIGINT (Ctrl-C) and SIGTERM raise
  ``KeyboardInterrupt`` in the main thread, so ``kill PID`` cleans up (saves
  checkpoints, stops pools and servers, prints the resume hint) exactly as
  Ctrl-C does. The first signal raises once; later ones are ignored while
  that interruption is handled (a second ``KeyboardInterrupt`` in an
  ``except``/``finally`` clause would escape the cleanup and kill the process
  with a traceback). The command line enters this block first thing, before
  its heavy imports.
* :func:`interrupted` tells whether a signal arrived in the block, also when
  a library swallowed its ``KeyboardInterrupt`` (some catch
  ``BaseException`` around optional imports); :func:`check_interrupted`
  raises it again, and the commit of output files calls it, so an
  interrupted run writes nothing.
* :func:`interrupts_deferred` holds a signal arriving within a block (a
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
from typing import Any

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

    The worker dies with ``parent_pid``, takes SIGTERM's default action (a
    forked worker would otherwise inherit the parent's handler) and ignores
    SIGINT: Ctrl-C in a terminal reaches every process of its group, and the
    parent, interrupted, stops its workers itself (a worker's own
    ``KeyboardInterrupt`` would print a traceback per worker).
    """
    with contextlib.suppress(ValueError, OSError):
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent_pid)


#: The exit code of an interrupted command (as :data:`multifinger.exceptions.INTERRUPT_EXIT_CODE`).
INTERRUPTED_EXIT = 130

#: The signals :func:`sigterm_as_interrupt` turns into one ``KeyboardInterrupt``.
INTERRUPT_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _SigtermState:
    """What :func:`sigterm_as_interrupt`'s handler does (main thread only)."""

    def __init__(self) -> None:
        self.depth = 0  # nested sigterm_as_interrupt blocks
        self.interrupted = False  # a signal raised; the block is cleaning up
        self.signum: int | None = None  # that signal (None: the block is ending)
        self.deferring = 0  # nested interrupts_deferred blocks
        self.pending: int | None = None  # a signal held by interrupts_deferred
        self.pid = os.getpid()  # the process whose block it is (a forked child is not)
        self.retry: threading.Timer | None = None  # a signal to send again (see _UNSAFE_CODE)
        self.exit_line: str | None = None  # set: a signal prints it and ends the process


_state = _SigtermState()


#: Code where a ``KeyboardInterrupt`` must not be raised: llvmlite's ctypes callbacks
#: (numba compiling) drop it with a traceback ("Exception ignored on calling ctypes
#: callback function"). A signal arriving there is sent again a moment later.
_UNSAFE_CODE = (f"{os.sep}llvmlite{os.sep}",)

#: Where installed packages live. While one of them runs its module body (it is
#: being imported), an interruption waits: some catch ``BaseException`` around
#: their optional imports (trimesh) and go on half-imported, failing later with
#: a TypeError of their own.
_THIRD_PARTY = (f"{os.sep}site-packages{os.sep}", f"{os.sep}dist-packages{os.sep}")

#: Seconds after which a signal that arrived in unsafe code is sent again.
_RETRY_DELAY = 0.02


def _in_unsafe_code(frame: object) -> bool:
    """Whether ``KeyboardInterrupt`` raised in ``frame`` could be lost (see above)."""
    f: Any = frame
    depth = 0
    while f is not None:
        name = f.f_code.co_filename
        if depth < 2 and any(part in name for part in _UNSAFE_CODE):
            return True
        if (
            f.f_code.co_name == "<module>"
            and f.f_globals.get("__name__") != "__main__"  # being imported, not run
            and any(part in name for part in _THIRD_PARTY)
        ):
            return True
        f, depth = f.f_back, depth + 1
    return False


def _retry_later(signum: int) -> None:
    timer = threading.Timer(_RETRY_DELAY, os.kill, (os.getpid(), signum))
    timer.daemon = True
    _state.retry = timer
    timer.start()


def _raise_interrupt(signum: int, frame: object) -> None:
    """The handler: raise ``KeyboardInterrupt`` once, hold it, or ignore it."""
    if os.getpid() != _state.pid:  # a forked worker before its initializer
        if signum != signal.SIGINT:  # SIGTERM: the parent stopping it; die as by default
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
        return  # Ctrl-C reaching the whole group: the parent stops its workers
    if _state.exit_line is not None:  # nothing to undo yet: end at once (see exit_at_once)
        with contextlib.suppress(OSError):
            os.write(2, _state.exit_line.encode() + b"\n")
        os._exit(INTERRUPTED_EXIT)
    if _state.interrupted:  # the first one is being handled: do not interrupt its cleanup
        return
    if _state.deferring:
        _state.pending = signum
        return
    if _in_unsafe_code(frame):
        _state.pending = signum  # interrupted() already says so
        _retry_later(signum)
        return
    _state.interrupted, _state.signum, _state.pending = True, signum, None
    raise KeyboardInterrupt(f"signal {signum}")


def exit_at_once(line: str | None, *, install: bool = False) -> None:
    """From now on (until called with None) a signal writes ``line`` and ends the process.

    For a process that has nothing to clean up or undo yet: the command line
    while it imports its modules and parses its arguments. The process ends
    with ``os._exit`` and exit code 130 without raising anything, so a
    library that swallows ``KeyboardInterrupt`` during its import cannot go
    on half-imported, and the end is immediate.

    Args:
        line: The one line written to stderr; None: signals raise
            ``KeyboardInterrupt`` again (in a :func:`sigterm_as_interrupt`
            block).
        install: Also install the handler for SIGINT and SIGTERM now
            (outside any block: the first lines of the program).
    """
    _state.exit_line = line
    if install and _main_thread():
        with contextlib.suppress(ValueError, OSError):
            _state.pid = os.getpid()
            for sig in INTERRUPT_SIGNALS:
                signal.signal(sig, _raise_interrupt)


def interrupted() -> bool:
    """Whether SIGINT or SIGTERM arrived in the current :func:`sigterm_as_interrupt` block.

    True from the first signal to the end of the outermost block, also when
    the ``KeyboardInterrupt`` it raised was caught and dropped by a library.
    """
    return _state.signum is not None or _state.pending is not None


def check_interrupted() -> None:
    """Raise ``KeyboardInterrupt`` if :func:`interrupted` and unhandled: call before a commit.

    Writes made while the interruption is being handled (in an ``except`` or
    ``finally`` clause, an ``__exit__``, where ``sys.exc_info()`` holds the
    ``KeyboardInterrupt``: the checkpoint of the last generation) and writes
    from other threads (the background checkpoint writer) pass; in the
    normal flow after a swallowed interruption, nothing is committed.

    Raises:
        KeyboardInterrupt: If a signal arrived in the block and its
            ``KeyboardInterrupt`` is not being handled (it was swallowed).
    """
    if not _main_thread() or isinstance(sys.exc_info()[1], KeyboardInterrupt):
        return
    if interrupted():
        signum = _state.signum if _state.signum is not None else _state.pending
        _state.interrupted, _state.signum, _state.pending = True, signum, None
        raise KeyboardInterrupt(f"signal {signum}")


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def interrupt_handled() -> None:
    """Mark the interruption as handled: the run goes on and may commit its outputs.

    For a command whose normal end is Ctrl-C (a live view, which then writes
    its HTML page): :func:`interrupted` is False again, while later signals
    stay ignored until the block ends.
    """
    _state.signum = None
    _state.pending = None


@contextlib.contextmanager
def sigterm_as_interrupt(*, restore: bool = True) -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM raise ``KeyboardInterrupt`` (main thread only).

    Only the first signal raises; later ones are ignored until the outermost
    block ends, so the handling of the first (``except``/``finally`` clauses,
    pool shutdown, the last message) runs to its end. Blocks nest: an inner
    one keeps the outer one's handler and state.

    Args:
        restore: Whether the outermost block restores the previous handlers
            when it ends. A process about to exit passes False: the signals
            are then ignored from the end of the block on, so a Ctrl-C while
            the interpreter shuts down (pools joined, files closed) prints
            nothing and changes nothing.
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
        old = {sig: signal.signal(sig, _raise_interrupt) for sig in INTERRUPT_SIGNALS}
    except (ValueError, OSError):  # pragma: no cover - no signals here
        yield
        return
    _state.depth, _state.interrupted, _state.pending = 1, False, None
    _state.signum, _state.pid = None, os.getpid()
    try:
        yield
    finally:
        _state.interrupted = True  # a signal from here on is ignored, not raised in here
        if _state.retry is not None:
            _state.retry.cancel()
            _state.retry = None
        try:
            for sig, handler in old.items():
                signal.signal(sig, handler if restore else signal.SIG_IGN)
        finally:
            _state.depth, _state.interrupted, _state.pending = 0, False, None
            _state.signum = None


@contextlib.contextmanager
def interrupts_deferred() -> Iterator[None]:
    """A signal arriving within the block raises ``KeyboardInterrupt`` at its end.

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
    "INTERRUPT_SIGNALS",
    "WATCHDOG_PERIOD",
    "check_interrupted",
    "child_command",
    "die_with_parent",
    "exit_at_once",
    "interrupt_handled",
    "interrupted",
    "interrupts_deferred",
    "pool_worker_init",
    "sigterm_as_interrupt",
]

if __name__ == "__main__":
    sys.path.pop(0)  # this file's folder (multifinger/) must not shadow modules
    _main(sys.argv[1:])

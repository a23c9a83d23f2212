"""Output files: checked before the work, written atomically, never left half-done.

Every file a command writes goes through this module:

* :func:`check_output_file` and :func:`check_output_dir` say, before any long
  computation and without creating anything, why a path cannot be written
  (it is a folder, it sits under a file, its folder is not writable), as an
  :class:`~multifinger.exceptions.OutputPathError` naming the option;
* :func:`atomic_path` yields a temporary name next to the target (same
  suffix, so ``numpy.savez`` and ``matplotlib`` keep the format) and renames
  it onto the target only if the block succeeds;
* :class:`OutputGroup` does the same for several files at once (the ``.npz``,
  ``.csv`` and ``summary.json`` of a simulation): all appear, or none, and the
  folders it had to create are removed again on failure;
* :func:`check_file_name` and :func:`output_file` keep a name taken from a
  user's file (a scenario's ``name``) from leaving its output folder;
* :func:`output_lock` (and the :func:`locks_folders` decorator of the CLI
  handlers) holds a folder for one run: a second run into it is refused, and
  the temporary files a killed run left there are removed
  (:func:`remove_stale_temporaries`).

The rules are described in ``docs/files.md``.
"""

from __future__ import annotations

import contextlib
import errno
import functools
import logging
import os
import re
import secrets
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path
from types import TracebackType
from typing import Any, TypeVar

from multifinger.exceptions import OutputLockedError, OutputPathError, SpecError
from multifinger.lifecycle import check_interrupted, interrupts_deferred

try:  # POSIX; elsewhere folders are not locked
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None  # type: ignore[assignment]

log = logging.getLogger(__name__)

#: A name that becomes (part of) an output file name: letters, digits, ``_``,
#: ``-`` and ``.``, 1 to 100 characters, not starting with ``.`` or ``-``.
NAME_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")
#: What :data:`NAME_PATTERN` means, for error messages.
NAME_RULE = (
    "must be 1-100 letters, digits, '_', '-' or '.' (not first), without '..', "
    "since it names output files (no path separator, no absolute path)"
)
#: The lock file :func:`output_lock` keeps in a folder while a run writes into it.
LOCK_NAME = ".multifinger.lock"
#: Names of this module's temporary files and folders: ``.{stem}.{8 hex}.tmp{suffix}``.
TEMPORARY_PATTERN = re.compile(r"\..+\.[0-9a-f]{8}\.tmp(\.[A-Za-z0-9_-]+)?")


def _first_existing(path: Path) -> Path:
    """``path`` or its nearest existing ancestor."""
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _reason(e: OSError) -> str:
    if e.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        return "is not writable (permission denied)"
    if e.errno == errno.ENOSPC:
        return "cannot be written: no space left on the device"
    if e.errno == errno.ENOTDIR:
        return "sits under a file, not a folder"
    if e.errno == errno.EISDIR:
        return "is a folder, not a file"
    return f"cannot be written ({e.strerror or e})"


def check_output_dir(path: str | Path, option: str) -> Path:
    """Check that folder ``path`` exists and is writable, or can be created.

    Nothing is created.

    Args:
        path: The output folder.
        option: The option or argument that named it, e.g. ``--out``.

    Raises:
        OutputPathError: If it is a file, sits under a file, or cannot be
            written.
    """
    p = Path(path)
    base = _first_existing(p)
    if not base.is_dir():
        if base == p:
            raise OutputPathError(option, str(p), "is a file, not a folder")
        raise OutputPathError(option, str(p), f"sits under the file {base}, not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        where = "" if base == p else f" (its folder {base} is read-only)"
        raise OutputPathError(option, str(p), f"is not writable{where}")
    return p


def check_output_file(path: str | Path, option: str, *, create_dirs: bool = False) -> Path:
    """Check that file ``path`` can be written (created or replaced); nothing is created.

    Args:
        path: The output file.
        option: The option or argument that named it, e.g. ``--html``.
        create_dirs: Whether its missing folders will be created (else they
            must exist).

    Raises:
        OutputPathError: If it is a folder, sits under a file, or its folder is
            not writable.
    """
    p = Path(path)
    if p.is_dir():
        raise OutputPathError(option, str(p), "is a folder, not a file")
    parent = p.parent if str(p.parent) else Path(".")
    base = _first_existing(parent)
    if not base.is_dir():
        raise OutputPathError(option, str(p), f"sits under the file {base}, not a folder")
    if not create_dirs and base != parent:
        raise OutputPathError(option, str(p), f"its folder {parent} does not exist")
    if not os.access(base, os.W_OK | os.X_OK):
        raise OutputPathError(option, str(p), f"is not writable (its folder {base} is read-only)")
    return p


def check_file_name(name: Any, field: str) -> str:
    """Check that ``name`` can be used as (the stem of) a file name in an output folder.

    Args:
        name: The name, e.g. a scenario's ``name``.
        field: The field that holds it, named in the error.

    Returns:
        ``name``.

    Raises:
        SpecError: If it is not a string matching :data:`NAME_PATTERN`, or
            holds ``..`` (a path separator, an absolute path, a hidden or
            empty name are all refused).
    """
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name) or ".." in name:
        raise SpecError(field, name, NAME_RULE)
    return name


def output_file(folder: str | Path, name: str, option: str = "--out") -> Path:
    """``folder / name``, refused if ``name`` is not one plain file name.

    A second line of defence behind :func:`check_file_name`: whatever built
    ``name``, the file is directly inside ``folder``.

    Raises:
        OutputPathError: If ``name`` holds a path separator, is ``.``/``..``,
            is hidden or absolute.
    """
    p = Path(name)
    if (
        not name
        or p.is_absolute()
        or p.name != name
        or name in (".", "..")
        or name.startswith(".")
        or "/" in name
        or os.sep in name
        or (os.altsep is not None and os.altsep in name)
    ):
        raise OutputPathError(
            option, str(Path(folder) / name), "is not a plain file name inside the folder"
        )
    return Path(folder) / name


def _temporary_name(target: Path) -> Path:
    return target.with_name(f".{target.stem}.{secrets.token_hex(4)}.tmp{target.suffix}")


def _made_dirs(folder: Path) -> list[Path]:
    """Create ``folder`` (and parents); return the folders that were created, deepest last."""
    missing = []
    p = folder
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    folder.mkdir(parents=True, exist_ok=True)
    return list(reversed(missing))


def _remove_dirs(created: list[Path]) -> None:
    for d in reversed(created):
        with contextlib.suppress(OSError):
            d.rmdir()  # only if empty


class OutputGroup:
    """Several output files that appear together, or not at all.

    Use :meth:`path` to get the temporary name to write each file to; when the
    ``with`` block ends without an exception every file is renamed onto its
    target; otherwise the temporary files, and the folders created for them,
    are removed. An ``OSError`` is re-raised as an
    :class:`~multifinger.exceptions.OutputPathError` naming ``option``.

    Args:
        option: The option that named the outputs, e.g. ``--out``.
        create_dirs: Create missing folders of the targets (removed again on
            failure); otherwise a missing folder is an error.
    """

    def __init__(self, option: str, *, create_dirs: bool = False) -> None:
        self.option = option
        self.create_dirs = create_dirs
        self._pending: list[tuple[Path, Path]] = []
        self._created: list[Path] = []

    def path(self, target: str | Path) -> Path:
        """A temporary file name next to ``target``, renamed onto it on success."""
        t = Path(target)
        parent = t.parent if str(t.parent) else Path(".")
        if not self.create_dirs and not parent.is_dir():
            check_output_file(t, self.option)  # names the reason
            raise OutputPathError(self.option, str(t), f"its folder {parent} does not exist")
        try:
            self._created += _made_dirs(parent)
        except OSError as e:
            raise OutputPathError(self.option, str(t), _reason(e)) from None
        tmp = _temporary_name(t)
        self._pending.append((tmp, t))
        return tmp

    def write_text(self, target: str | Path, text: str) -> Path:
        """Write ``text`` (UTF-8) as ``target``; return the target."""
        tmp = self.path(target)
        try:
            tmp.write_text(text, encoding="utf-8")
        except OSError as e:
            raise OutputPathError(self.option, str(target), _reason(e)) from None
        return Path(target)

    def __enter__(self) -> OutputGroup:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if kind is None:
            try:
                check_interrupted()  # a Ctrl-C a library swallowed: commit nothing
                for _, target in self._pending:  # all checked before the first rename
                    if target.is_dir():
                        raise OutputPathError(self.option, str(target), "is a folder, not a file")
                with interrupts_deferred():  # all renamed, or none: not cut by a SIGTERM
                    for tmp, target in self._pending:
                        os.replace(tmp, target)
            except OSError as e:
                self._discard()
                if isinstance(e, OutputPathError):
                    raise
                raise OutputPathError(self.option, str(target), _reason(e)) from None
            except BaseException:
                self._discard()
                raise
            return
        self._discard()
        if isinstance(exc, OSError) and not isinstance(exc, OutputPathError):
            for tmp, target in self._pending:  # a write to one of ours failed
                if exc.filename is not None and Path(exc.filename) == tmp:
                    raise OutputPathError(self.option, str(target), _reason(exc)) from None

    def _discard(self) -> None:
        for tmp, _ in self._pending:
            with contextlib.suppress(OSError):
                tmp.unlink()
        _remove_dirs(self._created)


@contextlib.contextmanager
def atomic_path(target: str | Path, option: str = "output") -> Iterator[Path]:
    """Yield a temporary name for ``target``; rename it onto ``target`` on success.

    Args:
        target: The file to write.
        option: Named in the error if the file cannot be written.

    Raises:
        OutputPathError: If the file or its folder cannot be written.
    """
    with OutputGroup(option) as group:
        yield group.path(target)


def atomic_write_text(target: str | Path, text: str, option: str = "output") -> Path:
    """Write ``text`` (UTF-8) to ``target`` atomically; return ``target`` as a Path."""
    with OutputGroup(option) as group:
        return group.write_text(target, text)


def atomic_write_bytes(target: str | Path, blob: bytes, option: str = "output") -> Path:
    """Write ``blob`` to ``target`` atomically (flushed to disk); return ``target``."""
    with atomic_path(target, option) as tmp:
        with open(tmp, "wb") as f:
            f.write(blob)
            f.flush()
            os.fsync(f.fileno())
    return Path(target)


@contextlib.contextmanager
def staged_dir(target: str | Path, option: str = "--out") -> Iterator[Path]:
    """Yield an empty temporary folder; on success move its files into ``target``.

    For code that writes many files into a folder (the paper's reproduction):
    the files are written into a hidden folder inside ``target``
    (``.stage.{hex}.tmp``, the pattern :func:`remove_stale_temporaries`
    removes) and moved into ``target`` (replacing files of the same names,
    keeping the others) only when the block succeeds; on failure the
    temporary folder is removed, and ``target`` too if this call created it.

    Raises:
        OutputPathError: If ``target`` cannot be written.
    """
    t = Path(target)
    check_output_dir(t, option)
    created: list[Path] = []
    try:
        created = _made_dirs(t)
        stage = t / f".stage.{secrets.token_hex(4)}.tmp"
        stage.mkdir()
    except OSError as e:
        _remove_dirs(created)
        raise OutputPathError(option, str(t), _reason(e)) from None
    try:
        yield stage
        check_interrupted()  # a Ctrl-C a library swallowed: commit nothing
        for src in sorted(stage.rglob("*")):
            if src.is_dir():
                continue
            dst = t / src.relative_to(stage)
            if dst.is_dir():
                raise OutputPathError(option, str(dst), "is a folder, not a file")
            dst.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, dst)
    except OSError as e:
        shutil.rmtree(stage, ignore_errors=True)
        _remove_dirs(created)
        ours = e.filename is None or str(e.filename).startswith((str(stage), str(t)))
        if isinstance(e, OutputPathError) or not ours:
            raise
        raise OutputPathError(option, str(t), _reason(e)) from None
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        _remove_dirs(created)
        raise
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def remove_stale_temporaries(folder: str | Path) -> list[Path]:
    """Remove the temporary files and folders a killed run left in ``folder``.

    Only names of this module's own pattern (:data:`TEMPORARY_PATTERN`,
    ``.{stem}.{8 hex}.tmp{suffix}``) are removed, in ``folder`` and in its
    direct subfolders (``checkpoint/``, ``runs/``); symbolic links are not
    followed. Call it only while holding the folder's :func:`output_lock`
    (which does), so that no live run's temporary file is taken.

    Returns:
        The paths removed.
    """
    root = Path(folder)
    removed: list[Path] = []
    places = [root]
    with contextlib.suppress(OSError):
        places += sorted(
            p
            for p in root.iterdir()
            if p.is_dir() and not p.is_symlink() and not TEMPORARY_PATTERN.fullmatch(p.name)
        )
    for place in places:
        try:
            entries = sorted(place.iterdir())
        except OSError:
            continue
        for p in entries:
            if not TEMPORARY_PATTERN.fullmatch(p.name):
                continue
            try:
                if p.is_dir() and not p.is_symlink():
                    shutil.rmtree(p)
                else:
                    p.unlink()
            except OSError as e:
                log.warning("cannot remove the leftover temporary %s: %s", p, e.strerror or e)
                continue
            removed.append(p)
    if removed:
        log.info(
            "removed %d temporary file(s) an interrupted run left in %s: %s",
            len(removed),
            root,
            ", ".join(p.name for p in removed),
        )
    return removed


#: Folders this process holds (real path -> [lock fd, depth]): a nested
#: :func:`output_lock` of the same folder (the CLI's, then the library's) is a no-op.
_HELD: dict[str, list[int]] = {}


def _holder(lock: Path) -> str:
    with contextlib.suppress(OSError, ValueError):
        pid = int(lock.read_text(encoding="ascii").split()[0])
        return f" (process {pid})"
    return ""


@contextlib.contextmanager
def output_lock(folder: str | Path, option: str = "--out") -> Iterator[Path]:
    """Hold ``folder`` for this run: a second run into it at the same time is refused.

    The folder is created if missing (and removed again at the end if it is
    still empty). The lock is an exclusive :func:`fcntl.flock` on
    ``folder/.multifinger.lock`` (:data:`LOCK_NAME`), which holds the
    process id; the kernel releases it when the process dies, even by
    SIGKILL, so a killed run never blocks the next one. On entry the
    temporary files a killed run left in the folder are removed
    (:func:`remove_stale_temporaries`); on exit the lock file is deleted.
    Nested calls for the same folder in one process are allowed.

    Args:
        folder: The output folder.
        option: The option that named it, e.g. ``--out``.

    Raises:
        OutputLockedError: If another process holds the folder.
        OutputPathError: If the folder cannot be created or written.
    """
    p = check_output_dir(folder, option)
    key = os.path.realpath(p)
    if key in _HELD:
        _HELD[key][1] += 1
        try:
            yield p
        finally:
            _HELD[key][1] -= 1
        return
    try:
        created = _made_dirs(p)
    except OSError as e:
        raise OutputPathError(option, str(p), _reason(e)) from None
    lock = p / LOCK_NAME
    fd = -1
    try:
        while fcntl is not None:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                fd = -1
                raise OutputLockedError(option, str(p), _holder(lock)) from None
            try:  # the holder before us may have deleted the file we opened
                same = os.stat(lock).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
            fd = -1
        if fd >= 0:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode("ascii"))
    except OSError as e:
        if fd >= 0:
            os.close(fd)
        _remove_dirs(created)
        if isinstance(e, OutputPathError):
            raise
        raise OutputPathError(option, str(p), _reason(e)) from None
    _HELD[key] = [fd, 1]
    try:
        remove_stale_temporaries(p)
        yield p
    finally:
        del _HELD[key]
        if fd >= 0:
            with contextlib.suppress(OSError):
                lock.unlink()  # while still locked: a waiting opener sees a new file
            os.close(fd)
        _remove_dirs(created)


_Handler = TypeVar("_Handler", bound=Callable[..., Any])


def locks_folders(*options: str) -> Callable[[_Handler], _Handler]:
    """Decorate a CLI handler ``f(args)`` to hold the folders of ``options`` while it runs.

    Each option (``"--out"``, ``"--checkpoint"``) names the attribute of
    ``args`` (``out``, ``checkpoint``); a None value is skipped. Every folder
    is checked before any is created or locked.
    """

    def decorate(handler: _Handler) -> _Handler:
        @functools.wraps(handler)
        def run(args: Any, *rest: Any, **kwargs: Any) -> int:
            folders = []
            for option in options:
                value = getattr(args, option.lstrip("-").replace("-", "_"), None)
                if value is not None:
                    folders.append((check_output_dir(value, option), option))
            with contextlib.ExitStack() as stack:
                for folder, option in folders:
                    stack.enter_context(output_lock(folder, option))
                return handler(args, *rest, **kwargs)

        return run  # type: ignore[return-value]

    return decorate


def locks_keyword(keyword: str, option: str) -> Callable[[_Handler], _Handler]:
    """Decorate a library function to hold the folder given as its ``keyword`` argument.

    For :func:`~multifinger.tuning.tune` and
    :func:`~multifinger.robustness.run_campaign`, whose ``checkpoint=``
    folder two runs must not share; nested in the CLI's lock of the same
    folder it is a no-op (see :func:`output_lock`).
    """

    def decorate(fn: _Handler) -> _Handler:
        @functools.wraps(fn)
        def run(*args: Any, **kwargs: Any) -> Any:
            folder = kwargs.get(keyword)
            if folder is None:
                return fn(*args, **kwargs)
            with output_lock(folder, option):
                return fn(*args, **kwargs)

        return run  # type: ignore[return-value]

    return decorate


__all__ = [
    "LOCK_NAME",
    "NAME_PATTERN",
    "TEMPORARY_PATTERN",
    "OutputGroup",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_file_name",
    "check_output_dir",
    "check_output_file",
    "locks_folders",
    "locks_keyword",
    "output_file",
    "output_lock",
    "remove_stale_temporaries",
    "staged_dir",
]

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
  folders it had to create are removed again on failure.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
from collections.abc import Iterator
from pathlib import Path
from types import TracebackType

from multifinger.exceptions import OutputPathError
from multifinger.lifecycle import check_interrupted, interrupts_deferred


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
    the files are written next to ``target`` and moved into it (replacing
    files of the same names, keeping the others) only when the block
    succeeds; on failure the temporary folder is removed and ``target`` is as
    it was.

    Raises:
        OutputPathError: If ``target`` cannot be written.
    """
    import shutil

    t = Path(target)
    check_output_dir(t, option)
    created: list[Path] = []
    try:
        created = _made_dirs(t.parent if str(t.parent) else Path("."))
        stage = t.with_name(f".{t.name}.{secrets.token_hex(4)}.tmp")
        stage.mkdir()
    except OSError as e:
        _remove_dirs(created)
        raise OutputPathError(option, str(t), _reason(e)) from None
    try:
        yield stage
        check_interrupted()  # a Ctrl-C a library swallowed: commit nothing
        created += _made_dirs(t)
        for src in sorted(stage.rglob("*")):
            if src.is_dir():
                continue
            dst = t / src.relative_to(stage)
            if dst.is_dir():
                raise OutputPathError(option, str(dst), "is a folder, not a file")
            dst.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, dst)
    except OSError as e:
        _remove_dirs(created)
        ours = e.filename is None or str(e.filename).startswith((str(stage), str(t)))
        if isinstance(e, OutputPathError) or not ours:
            raise
        raise OutputPathError(option, str(t), _reason(e)) from None
    except BaseException:
        _remove_dirs(created)
        raise
    finally:
        shutil.rmtree(stage, ignore_errors=True)


__all__ = [
    "OutputGroup",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output_dir",
    "check_output_file",
    "staged_dir",
]

"""Atomic file writes: a reader never sees a half-written file, a failed write leaves none.

The content goes to a temporary file in the destination's directory, is flushed and
fsynced, then renamed over the destination (``os.replace`` is atomic on POSIX and Windows).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Iterator

__all__ = ["atomic_path", "atomic_write_bytes", "atomic_write_text", "remove_stale_temporaries",
           "OutputPathError", "check_output_dir", "check_output_file"]


class OutputPathError(ValueError):
    """An output path cannot be written; the message names the path and why."""


@contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success it replaces ``path``.

    For writers that want a file name (``np.savez``, ``cv2.VideoWriter``). The temporary
    name keeps ``path``'s suffix (or ``suffix``) so format detection by extension works.
    On any exception the temporary file is removed and ``path`` is left untouched.
    """
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise FileNotFoundError(f"cannot write {target}: directory {directory} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=suffix or target.suffix,
                                   dir=directory)
    except OSError as exc:  # name the target, not the temporary file
        raise OutputPathError(f"cannot write {target}: {exc.strerror or exc}") from None
    os.close(fd)
    tmp_path = Path(tmp)
    # mkstemp creates the file 0600; give it the permissions a plain open() would.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)
    try:
        yield tmp_path
        with open(tmp_path, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp_path, target)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def _write(path: str | os.PathLike, mode: str, writer: Callable[[IO], None]) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, mode) as f:
            writer(f)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    _write(path, "wb", lambda f: f.write(data))


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    _write(path, "w", lambda f: f.write(text))


def remove_stale_temporaries(directory: str | os.PathLike, names) -> list[Path]:
    """Delete the temporary files `atomic_path` leaves in ``directory`` for the targets
    ``names`` when its process is killed mid-write (``.NAME.XXXX.npz``, and the nested
    ``..NAME.XXXX.npz.YYYY.npz`` of an atomic write inside another). Returns what was
    removed. Call it only where no other process is writing these targets."""
    directory = Path(directory)
    if not directory.is_dir():
        return []
    removed = []
    for entry in directory.iterdir():
        bare = entry.name.lstrip(".")
        if (entry.name.startswith(".") and entry.is_file()
                and any(bare.startswith(f"{name}.") for name in names)):
            entry.unlink(missing_ok=True)
            removed.append(entry)
    return removed


def _probe(directory: Path, target: Path) -> None:
    """Create and remove a temporary file in ``directory`` (an existing directory): the
    only test that also holds for root and for read-only file systems."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".camp-probe.", dir=directory)
    except OSError as exc:
        raise OutputPathError(f"cannot write {target}: {directory} is not writable "
                              f"({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(tmp)


def _existing_ancestor(path: Path, target: Path) -> Path:
    for parent in (path, *path.parents):
        if parent.exists():
            if not parent.is_dir():
                raise OutputPathError(f"cannot write {target}: {parent} is a file, not a "
                                      "directory")
            return parent
    return Path(".")


def check_output_dir(path: str | os.PathLike) -> Path:
    """Raise `OutputPathError` unless ``path`` is, or can be created as, a writable
    directory. Creates nothing (a probe file is made and removed at once)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputPathError(f"cannot write into {path}: it is an existing file, not a directory")
    _probe(_existing_ancestor(path.absolute(), path), path)
    return path


def check_output_file(path: str | os.PathLike, suffixes: tuple[str, ...] = (),
                      create_parent: bool = False) -> Path:
    """Raise `OutputPathError` unless ``path`` can be written as a file: one of
    ``suffixes`` (if given; case-insensitive), not a directory, in a writable directory
    (existing, or with ``create_parent`` creatable under a writable ancestor)."""
    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        raise OutputPathError(f"{path}: unknown extension {path.suffix or '(none)'!r}; use "
                              f"{' or '.join(suffixes)}")
    if path.is_dir():
        raise OutputPathError(f"cannot write {path}: it is a directory")
    parent = path.absolute().parent
    if not create_parent and not parent.is_dir():
        raise OutputPathError(f"cannot write {path}: directory {path.parent} does not exist")
    _probe(_existing_ancestor(parent, path), path)
    return path

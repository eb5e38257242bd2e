"""Files `train` writes beside its model: never half written, and no litter left by a killed run.

Everything is written under a temporary name starting with TEMP_PREFIX (".train-") in the
target's own folder, then moved into place with os.replace (atomic within a file system):

- `scratch_dir(folder)`: a temporary folder (the model is exported into it under its final
  name, the archive's inner folder being named after the file);
- `atomic_write(path, write)`: `write(tmp)` fills a temporary file, which then replaces `path`.

A run killed with SIGKILL cannot clean up, so each temporary entry is held under an
exclusive flock(2) for as long as its run uses it (the kernel drops the lock when the
process dies, however it dies). `remove_stale(folder)` removes the ".train-*" entries
nobody holds: those of killed runs. An entry that another run in the same folder is
using right now is locked and left alone, so two `train`s can share an output folder.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

TEMP_PREFIX = ".train-"
_RETRIES = 5


def _lock(fd: int) -> bool:
    """Take the entry's lock (waiting for a cleaner that holds it); False if it was removed meanwhile."""
    fcntl.flock(fd, fcntl.LOCK_EX)
    return os.fstat(fd).st_nlink > 0


@contextlib.contextmanager
def scratch_dir(folder: Path | str) -> Iterator[Path]:
    """A locked temporary folder in `folder`, removed (with what is left in it) on exit."""
    for _ in range(_RETRIES):
        path = Path(tempfile.mkdtemp(prefix=TEMP_PREFIX, dir=folder))
        try:
            fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
        except FileNotFoundError:  # a cleaner took it before we could lock it: make another
            continue
        try:
            if not _lock(fd):
                continue
            try:
                yield path
            finally:
                shutil.rmtree(path, ignore_errors=True)
            return
        finally:
            os.close(fd)
    raise OSError(f"cannot make a temporary folder in {folder}")


def atomic_write(path: Path | str, write: Callable[[Path], object]) -> Path:
    """`write(tmp)` writes the file's content to `tmp` (in path's folder); it then replaces `path`.

    Readers see the old file or the whole new one, never a part; the temporary file is
    removed if `write` fails. The temporary name keeps path's suffix (for writers that
    pick a format by it).
    """
    path = Path(path)
    for _ in range(_RETRIES):
        fd, name = tempfile.mkstemp(prefix=TEMP_PREFIX, suffix="-" + path.name, dir=path.parent)
        tmp = Path(name)
        try:
            if not _lock(fd):
                continue
            try:
                write(tmp)
                os.chmod(tmp, 0o666 & ~_umask())  # as a plain open() would make it, not mkstemp's 0600
                with open(tmp, "rb+") as f:
                    os.fsync(f.fileno())
                os.replace(tmp, path)
            except BaseException:
                with contextlib.suppress(FileNotFoundError):
                    tmp.unlink()
                raise
            return path
        finally:
            os.close(fd)
    raise OSError(f"cannot make a temporary file in {path.parent}")


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def remove_stale(folder: Path | str) -> list[Path]:
    """Remove the ".train-*" entries of `folder` that no running `train` holds; returns them."""
    removed: list[Path] = []
    try:
        entries = list(Path(folder).glob(TEMP_PREFIX + "*"))
    except OSError:
        return removed
    for entry in entries:
        if entry.is_symlink() or not (entry.is_dir() or entry.is_file()):
            continue  # never ours
        try:
            fd = os.open(entry, os.O_RDONLY | os.O_NOFOLLOW | (os.O_DIRECTORY if entry.is_dir() else 0))
        except OSError:
            continue  # gone already, or not ours to open
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                continue  # a live run is using it
            if entry.is_dir():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                with contextlib.suppress(FileNotFoundError):
                    entry.unlink()
            if not entry.exists():
                removed.append(entry)
        finally:
            os.close(fd)
    return removed

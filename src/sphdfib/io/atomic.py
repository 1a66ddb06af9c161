"""Atomic file replacement helpers shared by the I/O writers.

A file written through these helpers is either absent/old or complete: the
content goes to a temporary file in the destination directory, which is
flushed, ``fsync``-ed and then moved over the destination with
:func:`os.replace` (atomic on POSIX and Windows when source and destination
are on the same file system, hence the same directory).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = [
    "RESUME_TIME_TOLERANCE",
    "TEMP_SUFFIX",
    "atomic_output",
    "atomic_write_bytes",
    "atomic_write_text",
    "fsync_directory",
]

#: Absolute tolerance used by all writers when a run resumes at ``resume_time``:
#: records with ``t > resume_time + RESUME_TIME_TOLERANCE`` are dropped.
RESUME_TIME_TOLERANCE = 1e-12

#: Suffix of the temporary files created next to the destination.
TEMP_SUFFIX = ".tmp"


def fsync_directory(directory: str | os.PathLike[str]) -> None:
    """Flush a directory entry to disk (best effort).

    Makes a preceding :func:`os.replace` durable on POSIX file systems. Silently
    does nothing where directories cannot be opened (e.g. Windows).

    Parameters
    ----------
    directory : path-like
        Directory whose entries should be persisted.
    """
    try:
        fd = os.open(os.fspath(directory), os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _fsync_path(path: Path) -> None:
    fd = os.open(os.fspath(path), os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Context manager yielding a temporary path that replaces ``path`` on success.

    The caller writes the complete file to the yielded path (with any library,
    e.g. h5py) and closes it before leaving the ``with`` block. On normal exit
    the temporary file is ``fsync``-ed and atomically moved to ``path``; on an
    exception it is removed and ``path`` is left untouched.

    The temporary file lives in the same directory, is hidden (leading dot) and
    ends with :data:`TEMP_SUFFIX`, so it never matches the destination's naming
    pattern.

    Parameters
    ----------
    path : path-like
        Final destination. Its parent directory must exist.

    Yields
    ------
    pathlib.Path
        Temporary path to write to (already created, empty).
    """
    dest = Path(path)
    directory = dest.parent
    if not directory.is_dir():
        raise FileNotFoundError(f"directory of {dest} does not exist: {directory}")
    fd, tmp_name = tempfile.mkstemp(dir=directory, prefix=f".{dest.name}.", suffix=TEMP_SUFFIX)
    os.close(fd)
    tmp = Path(tmp_name)
    # mkstemp creates 0600; give the final file the permissions of an ordinary new file
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        yield tmp
        _fsync_path(tmp)
        os.replace(tmp, dest)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    fsync_directory(directory)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Atomically replace ``path`` with ``data``.

    Parameters
    ----------
    path : path-like
        Destination file; its directory must exist.
    data : bytes
        Complete new content.
    """
    with atomic_output(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> None:
    """Atomically replace ``path`` with ``text``.

    Newlines are written verbatim (no platform translation).

    Parameters
    ----------
    path : path-like
        Destination file; its directory must exist.
    text : str
        Complete new content.
    encoding : str, optional
        Text encoding, UTF-8 by default.
    """
    atomic_write_bytes(path, text.encode(encoding))

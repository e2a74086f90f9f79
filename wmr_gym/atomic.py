"""Files written whole or not at all: a temporary file beside the target, fsync'ed, renamed over it.

A reader sees the old file or the new one, never a fragment: a crash, a SIGKILL or a full disk
during :func:`atomic_write` leaves the target as it was (and no temporary file, unless the process
was killed outright). The folder is fsync'ed after the rename, so the new name survives a power cut.
"""

from __future__ import annotations

import contextlib
import io
import os
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_open", "atomic_write", "fsync_dir"]


def fsync_dir(folder: str | os.PathLike) -> None:
    """Flush a folder's entries (a rename into it) to disk; a filesystem that cannot is let be."""
    try:
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write(path: str | os.PathLike, data: str | bytes) -> Path:
    """Write ``data`` (text is UTF-8) to ``path`` atomically (module docstring); the path written."""
    path = Path(path)
    payload = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    fsync_dir(path.parent)
    return path


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, newline: str | None = "") -> Iterator[io.StringIO]:
    """A text buffer whose content :func:`atomic_write` writes to ``path`` when the block ends without an error
    (for ``csv.writer``: ``newline=""`` as for a file opened for csv); nothing is written if it raises."""
    buf = io.StringIO(newline=newline)
    yield buf
    atomic_write(path, buf.getvalue())

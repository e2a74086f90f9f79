"""An output folder that holds exactly one run or none: locked, staged beside it, renamed into place.

``wmrtrack tune FILE --out DIR`` writes through :class:`OutputFolder`:

* **A lock.** ``.DIR.lock`` beside ``DIR`` is held (``flock``) for the whole run, so a second run into
  the same folder is refused at once (:class:`FolderBusy`); the lock file goes when the run ends.
* **No silent overwrite.** A ``DIR`` that exists and is not empty is refused (:class:`FolderNotEmpty`,
  naming ``--force``) unless ``force``, which replaces it whole: no file of the earlier run stays.
* **Staged.** Every file is written into ``.DIR.tmp-PID`` beside ``DIR`` and fsync'ed; :meth:`commit`
  renames that folder into place. A crash before the rename leaves ``DIR`` as it was; the next run
  into ``DIR`` removes the stale staging folder under the lock.
* **A checkpoint beside it.** :attr:`OutputFolder.partial` (``.DIR.partial``) keeps an interrupted
  run's checkpoint for ``--resume``; a finished run removes it.

With ``force``, the earlier folder is moved aside to ``.DIR.old-PID`` before the rename and then removed;
a crash between the two renames leaves it there, and the next run puts it back before anything else.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
from pathlib import Path

from wmr_gym.atomic import fsync_dir

__all__ = ["FolderBusy", "FolderNotEmpty", "OutputFolder"]


class FolderBusy(ValueError):
    """Another run holds the folder's lock."""


class FolderNotEmpty(ValueError):
    """The folder holds files and ``force`` was not given."""


class OutputFolder:
    """The output folder ``out`` of one run (module docstring); a context manager that holds its lock."""

    def __init__(self, out: str | os.PathLike, *, force: bool = False) -> None:
        self.out = Path(out).absolute()
        self.force = force
        parent, name = self.out.parent, self.out.name
        self.lock_path = parent / f".{name}.lock"
        self.staging = parent / f".{name}.tmp-{os.getpid()}"
        self.partial = parent / f".{name}.partial"
        self._fd: int | None = None
        self.committed = False
        self._keep_staging = False

    # --- the lock ------------------------------------------------------------------------------------------

    def _lock(self) -> None:
        self.out.parent.mkdir(parents=True, exist_ok=True)
        while True:
            fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise FolderBusy(
                    f"{self.out} is in use by another run (its lock {self.lock_path.name} is held)"
                ) from None
            try:  # the file we locked may have been unlinked by the run that held it: lock the one on disk
                same = os.stat(self.lock_path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                self._fd = fd
                return
            os.close(fd)

    def _unlock(self) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                self.lock_path.unlink()
            os.close(self._fd)
            self._fd = None

    # --- the folder ----------------------------------------------------------------------------------------

    def _recover(self) -> None:
        """Under the lock: put back a folder a crash left aside, drop stale staging folders."""
        parent, name = self.out.parent, self.out.name
        for old in sorted(parent.glob(f".{name}.old-*")):
            if not self.out.exists():
                os.rename(old, self.out)
            else:
                shutil.rmtree(old, ignore_errors=True)
        for stale in parent.glob(f".{name}.tmp-*"):
            shutil.rmtree(stale, ignore_errors=True)

    def check_empty(self) -> None:
        """FolderNotEmpty if ``out`` holds anything and ``force`` is not set; ValueError if it is a file."""
        if self.out.exists() and not self.out.is_dir():
            raise ValueError(f"{self.out} exists and is not a folder")
        if self.out.is_dir() and any(self.out.iterdir()) and not self.force:
            raise FolderNotEmpty(
                f"{self.out} holds an earlier run; pass --force to replace it whole, or give another --out"
            )

    def __enter__(self) -> OutputFolder:
        self._lock()
        try:
            self._recover()
            self.check_empty()
            self.staging.mkdir()
        except BaseException:
            self._unlock()
            raise
        return self

    def commit(self) -> Path:
        """Rename the staged folder into place (replacing an earlier one when forced); the folder's path."""
        for f in self.staging.iterdir():
            if f.is_file():
                with open(f, "rb") as fh:
                    os.fsync(fh.fileno())
        fsync_dir(self.staging)
        aside = None
        if self.out.exists():
            if any(self.out.iterdir()) and not self.force:  # filled since the check: never lose it
                self._keep_staging = True
                raise FolderNotEmpty(f"{self.out} was filled while this run worked; its results are in {self.staging}")
            aside = self.out.parent / f".{self.out.name}.old-{os.getpid()}"
            os.rename(self.out, aside)
        os.rename(self.staging, self.out)
        fsync_dir(self.out.parent)
        self.committed = True
        if aside is not None:
            shutil.rmtree(aside, ignore_errors=True)
        shutil.rmtree(self.partial, ignore_errors=True)
        return self.out

    def __exit__(self, *exc) -> None:
        try:
            if not self.committed and not self._keep_staging:
                shutil.rmtree(self.staging, ignore_errors=True)
        finally:
            self._unlock()

"""One run per output folder: an exclusive, non-blocking lock file that names its holder."""

from __future__ import annotations

import os
from pathlib import Path

from .errors import OutputError

LOCK = ".casadi-wake.lock"


def _in_use(path: Path) -> ValueError:
    return OutputError(f"--out {path.parent} is in use by another casadi-wake run (PID "
                       f"{_holder(path)}); wait for it to finish or choose another --out")


class FolderLock:
    """An exclusive, non-blocking lock on ``OUT/.casadi-wake.lock`` holding the owner's PID.
    The kernel releases it when the process dies, so a crashed run never blocks the next."""

    def __init__(self, folder: Path):
        self.path = Path(folder) / LOCK
        self.fd = None

    def acquire(self):
        for _ in range(3):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                _lock(fd)
            except OSError:
                os.close(fd)
                raise _in_use(self.path) from None
            try:   # the file may have been removed by its last owner in between: retry
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                self.fd = fd
                return self
            os.close(fd)
        raise OutputError(f"--out {self.path.parent}: could not take its lock")

    def check_free(self) -> None:
        """Refuse (one line, with the holder's PID) when a live run holds the lock; writes
        nothing (a missing lock file is free)."""
        try:
            fd = os.open(self.path, os.O_RDWR)
        except OSError:
            return
        try:
            _lock(fd)
        except OSError:
            raise _in_use(self.path) from None
        finally:
            os.close(fd)

    def release(self, remove: bool = True):
        if self.fd is None:
            return
        if remove:
            try:
                os.unlink(self.path)
            except OSError:
                pass
        os.close(self.fd)         # closing releases the lock
        self.fd = None


def _holder(path: Path) -> str:
    try:
        return path.read_text().strip() or "unknown"
    except OSError:
        return "unknown"


if os.name == "nt":  # pragma: no cover - exercised on Windows only
    import msvcrt

    def _lock(fd):
        msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
else:
    import fcntl

    def _lock(fd):
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)



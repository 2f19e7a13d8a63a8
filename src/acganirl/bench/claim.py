"""A bench process's claim on one run folder while an attempt at it runs, so that two bench processes
sharing a store never run, resume or record the same run at once.

The claim is an exclusive ``flock`` on a hidden file beside the folder (``.<name>.lock``), taken without
waiting and removed on release. It holds between processes of one machine, and across machines where the
store's file system supports ``flock``.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path


def claim_file(run_dir: Path) -> Path:
    """The lock file of the run folder ``run_dir``."""
    return run_dir.with_name(f".{run_dir.name}.lock")


class RunClaim:
    """A held claim; :meth:`take` makes one, :meth:`release` gives it up."""

    def __init__(self, fd: int, path: Path):
        self._fd, self.path = fd, path

    @classmethod
    def take(cls, run_dir: Path) -> RunClaim | None:
        """Claim ``run_dir`` for this process, or None where another process holds it."""
        path = claim_file(run_dir)
        path.parent.mkdir(parents=True, exist_ok=True)
        while True:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                return None
            try:
                current = os.stat(path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                current = False
            if current:
                os.write(fd, f"{os.getpid()}\n".encode())
                return cls(fd, path)
            os.close(fd)  # its holder released and removed the file after this process opened it: open anew

    def release(self) -> None:
        """Remove the lock file, then unlock (in that order: a process that opens the file in between finds
        it gone and opens the next one)."""
        self.path.unlink(missing_ok=True)
        os.close(self._fd)

"""A per-run lock file next to the store, so a run is never resumed while its process still runs.

The lock is an advisory ``flock`` on ``<store>.<run id>.lock``: the operating
system releases it when the process ends, however it ends (kill -9
included), so a crashed run's stale file never blocks ``softlab resume``.
On systems without ``fcntl`` the lock is a no-op.
"""

from __future__ import annotations

import os
from pathlib import Path

from softlab.errors import SoftlabError


class RunLock:
    def __init__(self, store_path: str | Path, run_id: str):
        self.path = Path(f"{store_path}.{run_id}.lock")
        self.run_id = run_id
        self._fd: int | None = None

    def acquire(self) -> "RunLock":
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            return self
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            try:
                pid = os.read(fd, 32).decode().strip()
            finally:
                os.close(fd)
            raise SoftlabError(f"run {self.run_id} is running in another process (pid {pid or '?'})",
                               hint="wait for it to end, or stop it; then resume") from None
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)
        finally:
            os.close(self._fd)
            self._fd = None

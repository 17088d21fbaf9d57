"""A per-run lock file next to the store, so a run is never resumed while its process still runs.

The lock is an advisory ``flock`` on ``<store>.<run id>.lock``: the operating
system releases it when the process ends, however it ends (kill -9
included), so a crashed run's stale file never blocks ``softlab resume``.
On systems without ``fcntl`` the lock is a no-op.

The file's name can never be too long for the file system: a run id (which
begins with the protocol's name) or a store name longer than a few dozen
characters is cut and followed by a short hash of the whole, so two runs
never share a lock. A lock file that cannot be written (disk full, read-only
directory) is a one-line StoreError, not a traceback.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

from softlab.errors import SoftlabError

#: the most characters of the store's name and of the run id kept in the lock file's name;
#: with the hash and suffix the name stays under 160 bytes (file systems allow 255)
NAME_PART = 64
RUN_PART = 64


def _short(text: str, keep: int) -> str:
    """text if short and plain, else its first characters and a hash of the whole (never too long)."""
    plain = re.sub(r"[^A-Za-z0-9._-]", "_", text)
    if plain == text and len(text.encode()) <= keep:
        return text
    return f"{plain[:keep - 11]}-{hashlib.sha256(text.encode()).hexdigest()[:10]}"


def lock_path(store_path: str | Path, run_id: str) -> Path:
    """``<store>.<run id>.lock`` beside the store, with each part bounded (see the module's docstring)."""
    store_path = Path(store_path)
    return store_path.with_name(f"{_short(store_path.name, NAME_PART)}.{_short(run_id, RUN_PART)}.lock")


def _write_pid(fd: int) -> None:
    """The holder's pid in the lock file (shown to whoever finds the run locked)."""
    os.ftruncate(fd, 0)
    os.write(fd, str(os.getpid()).encode())


class RunLock:
    def __init__(self, store_path: str | Path, run_id: str):
        self.path = lock_path(store_path, run_id)
        self.run_id = run_id
        self._fd: int | None = None

    def acquire(self) -> "RunLock":
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            return self
        from softlab.store.guard import explain_os

        hint = "free space or fix the directory's permissions, then run (or resume) again"
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise explain_os(exc, self.path, "create the run's lock file", hint=hint) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            try:
                pid = os.read(fd, 32).decode(errors="replace").strip()
            finally:
                os.close(fd)
            raise SoftlabError(f"run {self.run_id} is running in another process (pid {pid or '?'})",
                               hint="wait for it to end, or stop it; then resume") from None
        try:
            _write_pid(fd)
        except OSError as exc:
            os.close(fd)
            try:
                os.unlink(self.path)
            except OSError:
                pass
            raise explain_os(exc, self.path, "write the run's lock file", hint=hint) from None
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)
        except OSError:  # a file system gone read-only: the lock ends with the descriptor anyway
            pass
        finally:
            os.close(self._fd)
            self._fd = None

"""The store at its edges: which paths may be a store, and every SQLite or OS error as one clear line.

Each check raises a :class:`StoreError` (a SoftlabError: exit code 2, no
traceback) that says what is wrong, with which file, and what to do:

- :func:`check_path`: a directory, a device (``/dev/null``), a missing or
  empty file, a file that is not SQLite at all: refused before SQLite opens it;
- :func:`explain` turns an ``sqlite3.Error`` into disk full
  (:class:`StoreFull`), read-only (:class:`StoreReadOnly`), damaged
  (:class:`StoreDamaged`), locked or cannot-open;
- :func:`explain_os` does the same for an ``OSError`` from the lock file or an
  export (no space, read-only file system, permission denied).

What the store does at each edge is documented in docs/engine.md ("The
store at its edges").
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path
from typing import Iterable

from softlab.errors import Problem, ProblemsError, SoftlabError

SQLITE_MAGIC = b"SQLite format 3\x00"
#: the most damage notes one error lists (the count of the rest follows)
MAX_NOTES = 12
DAMAGED_HINT = ("keep a copy of the file; read commands show what is still readable; "
                "write new runs to a new --store")


class StoreError(SoftlabError):
    """The store file cannot be used as asked (exit code 2)."""


class NotAStore(StoreError):
    """The file exists but is no softlab store (another SQLite database, text, random bytes)."""


class StoreFull(StoreError):
    """The disk (or file system quota) is full: nothing more can be committed."""


class StoreReadOnly(StoreError):
    """The store file, its directory or its file system does not accept writes."""


class StoreDamaged(ProblemsError):
    """The store was edited or damaged. Exit code 1 when what is still readable was shown, else 2.

    ``notes`` are the things found wrong, each naming the table, run, trial or
    column; the first problem printed summarises them.
    """

    def __init__(self, path: str | Path, notes: Iterable[str], *, shown: bool = False, head: str | None = None):
        self.path = str(path)
        self.notes = list(dict.fromkeys(notes))
        self.exit_code = 1 if shown else 2
        n = len(self.notes)
        first = head or (f"the store {path} is damaged ({n} problem{'s' if n != 1 else ''} found)"
                         + ("; the output above is what is still readable" if shown else ""))
        problems = [Problem(first, hint=DAMAGED_HINT)]
        problems += [Problem(f"  damaged: {note}") for note in self.notes[:MAX_NOTES]]
        if n > MAX_NOTES:
            problems.append(Problem(f"  ... and {n - MAX_NOTES} more"))
        super().__init__(problems)


def check_path(path: str | Path, *, writing: bool) -> str:
    """What is at ``path``: "new" (nothing; writers create it), "empty" (0 bytes) or "sqlite".

    Refuses directories, devices, pipes, non-SQLite files and (for readers)
    missing or empty files, without opening them with SQLite.
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        if not writing:
            raise StoreError(f"no store at {path}",
                             hint="run a protocol first, or pass --store / set SOFTLAB_STORE") from None
        parent = path.parent
        if not parent.is_dir():
            raise StoreError(f"cannot open the store {path}: its directory {parent} does not exist",
                             hint="create the directory, or give another --store") from None
        return "new"
    except NotADirectoryError:
        raise StoreError(f"cannot open the store {path}: a part of the path is a file, not a directory",
                         hint="check --store / SOFTLAB_STORE") from None
    except OSError as exc:  # name too long, permission denied on a parent ...
        raise StoreError(f"cannot open the store {path}: {exc.strerror or exc}",
                         hint="check --store / SOFTLAB_STORE") from None
    if stat.S_ISDIR(st.st_mode):
        raise StoreError(f"cannot open the store {path}: it is a directory, not a store file",
                         hint=f"give a file path, e.g. --store {path / 'softlab-store.sqlite'}")
    if not stat.S_ISREG(st.st_mode):
        raise StoreError(f"cannot use {path} as a store: it is not a regular file (a device, pipe or socket)",
                         hint="give the path of a store file, e.g. --store softlab-store.sqlite")
    if st.st_size == 0:
        if writing:
            return "empty"
        raise NotAStore(f"{path} is an empty file, not a softlab store",
                        hint=f"`softlab run PROTOCOL --store {path}` makes it one")
    try:
        with open(path, "rb") as f:
            head = f.read(len(SQLITE_MAGIC))
    except OSError as exc:
        raise explain_os(exc, path, "read the store") from None
    if head != SQLITE_MAGIC:
        raise NotAStore(f"{path} is not a softlab store: it is not an SQLite database (its first bytes are not "
                        "SQLite's header: another kind of file, or a store whose header was overwritten)",
                        hint="check --store / SOFTLAB_STORE; softlab never writes into a file it did not make")
    return "sqlite"


def _name(exc: BaseException) -> str:
    return str(getattr(exc, "sqlite_errorname", "") or "")


def is_damage(exc: BaseException) -> bool:
    """An sqlite3 error that means the file's content is broken (not busy, full or read-only)."""
    name, msg = _name(exc), str(exc).lower()
    return (name.startswith(("SQLITE_CORRUPT", "SQLITE_NOTADB", "SQLITE_FORMAT"))
            or "malformed" in msg or "not a database" in msg or "no such table" in msg or "no such column" in msg)


def explain(exc: BaseException, path: str | Path, doing: str, hint: str | None = None) -> SoftlabError:
    """An sqlite3 error met while ``doing`` something to the store at ``path``, as one clear error."""
    name, msg = _name(exc), str(exc)
    low = msg.lower()
    if name.startswith("SQLITE_FULL") or "disk is full" in low:
        return StoreFull(f"disk full: could not {doing} in the store {path} ({msg})",
                         hint=hint or "free space on its disk (or give a --store elsewhere); "
                                      "everything committed before is kept")
    if name.startswith("SQLITE_READONLY") or "readonly database" in low or "read-only" in low:
        return StoreReadOnly(f"the store {path} is read-only: could not {doing} ({msg})",
                             hint="make the file, its directory and its file system writable, "
                                  "or give another --store")
    if is_damage(exc):
        return StoreDamaged(path, [f"{doing}: {msg}"])
    if name.startswith(("SQLITE_BUSY", "SQLITE_LOCKED")) or "locked" in low:
        return StoreError(f"the store {path} is locked by another process: could not {doing}",
                          hint="wait for the other process to finish, then try again")
    if name.startswith("SQLITE_CANTOPEN") or "unable to open" in low:
        return StoreError(f"cannot open the store {path}: {msg}",
                          hint="--store (or SOFTLAB_STORE) must name a file in a writable directory")
    if name.startswith("SQLITE_IOERR") or "i/o error" in low:
        return StoreError(f"I/O error on the store {path}: could not {doing} ({msg})",
                          hint=hint or "check the disk and the file system it is on")
    return StoreError(f"the store {path}: could not {doing} ({type(exc).__name__}: {msg})", hint=hint)


def explain_os(exc: OSError, path: str | Path, doing: str, hint: str | None = None) -> SoftlabError:
    """An OSError met while ``doing`` something with ``path`` (lock file, export file), as one clear error."""
    code = exc.errno
    what = exc.strerror or str(exc)
    if code in (errno.ENOSPC, getattr(errno, "EDQUOT", -1)):
        return StoreFull(f"disk full: could not {doing} {path} ({what})",
                         hint=hint or "free space on its disk, then try again")
    if code == errno.EROFS:
        return StoreReadOnly(f"could not {doing} {path}: the file system is read-only",
                             hint=hint or "give a path on a writable file system")
    if code in (errno.EACCES, errno.EPERM):
        return StoreReadOnly(f"could not {doing} {path}: permission denied",
                             hint=hint or "make it (and its directory) writable, or give another path")
    if code == errno.ENAMETOOLONG:
        return StoreError(f"could not {doing} {path}: the file name is too long",
                          hint=hint or "give a shorter path")
    return StoreError(f"could not {doing} {path}: {what}", hint=hint)

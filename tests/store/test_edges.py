"""The store at its edges: paths that are no store, files that are not softlab's, read-only files, long names.

Every case is one clear line and exit code 2 (no traceback), and nothing is
written that should not be: a foreign file stays byte-for-byte as it was.
"""

import hashlib
import os
import sqlite3

import pytest

import fakes_engine
from softlab.cli.app import main


from cli_run import cli


def digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def protocol(tmp_path):
    p = tmp_path / "fake.yaml"
    p.write_text(fakes_engine.protocol_text(participants=1, reps=1))
    return p


READS = {
    "runs": lambda store: ["runs", "--store", store],
    "show": lambda store: ["show", "somerun", "--store", store],
    "show-json": lambda store: ["show", "somerun", "--json", "--store", store],
    "export": lambda store: ["export", "somerun", "--out", store.parent / "out-dir", "--store", store],
    "resume": lambda store: ["resume", "somerun", "--headless", "--store", store],
    "monitor": lambda store: ["monitor", "somerun", "--store", store],
    "compare": lambda store: ["compare", "somerun", "--metric", "duration", "--within", "speed", "--store", store],
}


@pytest.mark.parametrize("command", sorted(READS))
def test_a_directory_as_store_is_one_line_for_every_command(command, pm, tmp_path, capsys):
    code, _, err = cli(capsys, *READS[command](tmp_path))
    assert code == 2 and "is a directory" in err and str(tmp_path) in err and "--store" in err
    assert len(err.strip().splitlines()) == 1


def test_run_into_a_directory_is_one_line(pm, protocol, tmp_path, capsys):
    code, _, err = cli(capsys, "run", protocol, "--store", tmp_path, "--headless")
    assert code == 2 and "is a directory" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("command", sorted(READS) + ["run"])
def test_dev_null_is_not_a_store(command, pm, protocol, tmp_path, capsys):
    if not os.path.exists("/dev/null"):  # pragma: no cover - not POSIX
        pytest.skip("no /dev/null here")
    args = ["run", protocol, "--headless", "--store", "/dev/null"] if command == "run" else READS[command](
        tmp_path / "x")[:-1] + ["/dev/null"]
    code, _, err = cli(capsys, *args)
    assert code == 2 and "/dev/null" in err and "not a regular file" in err


def _foreign_sqlite(path):
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE notes (id INTEGER PRIMARY KEY, text TEXT)")
    con.execute("INSERT INTO notes(text) VALUES ('my thesis data')")
    con.commit()
    con.close()


def test_run_into_another_programs_sqlite_file_refuses_and_leaves_it_untouched(pm, protocol, tmp_path, capsys):
    other = tmp_path / "other.sqlite"
    _foreign_sqlite(other)
    before = digest(other)
    code, out, err = cli(capsys, "run", protocol, "--store", other, "--headless")
    assert code == 2 and "not a softlab store" in err and str(other) in err and "untouched" in err
    assert digest(other) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fake.yaml", "other.sqlite"]  # no -wal, -shm, lock
    con = sqlite3.connect(other)
    assert [r[0] for r in con.execute("SELECT name FROM sqlite_master")] == ["notes"]


@pytest.mark.parametrize("command", sorted(READS))
def test_read_commands_call_another_sqlite_file_not_a_softlab_store(command, pm, tmp_path, capsys):
    other = tmp_path / "other.sqlite"
    _foreign_sqlite(other)
    before = digest(other)
    code, _, err = cli(capsys, *READS[command](other))
    assert code == 2 and "not a softlab store" in err and "schema version" not in err
    assert digest(other) == before


@pytest.mark.parametrize("content", [b"hello, this is a text file\n" * 40, bytes(range(256)) * 64],
                         ids=["text", "bytes"])
@pytest.mark.parametrize("command", sorted(READS) + ["run"])
def test_a_file_that_is_not_sqlite_is_not_a_store(command, content, pm, protocol, tmp_path, capsys):
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(content)
    args = ["run", protocol, "--headless", "--store", junk] if command == "run" else READS[command](junk)
    code, _, err = cli(capsys, *args)
    assert code == 2 and "not a softlab store" in err and "not an SQLite database" in err
    assert junk.read_bytes() == content


def test_an_empty_file_or_a_new_path_becomes_a_store_but_reads_say_what_it_is(pm, protocol, tmp_path, capsys):
    empty = tmp_path / "empty.sqlite"
    empty.write_bytes(b"")
    code, _, err = cli(capsys, "runs", "--store", empty)
    assert code == 2 and "empty file" in err and empty.stat().st_size == 0
    code, out, err = cli(capsys, "run", protocol, "--store", empty, "--headless")
    assert code == 0, err
    code, out, _ = cli(capsys, "runs", "--store", empty)
    assert code == 0 and "fake-run-" in out
    new = tmp_path / "sub" / "new.sqlite"
    code, _, err = cli(capsys, "run", protocol, "--store", new, "--headless")
    assert code == 2 and "does not exist" in err  # the directory: softlab does not make it
    (tmp_path / "sub").mkdir()
    code, _, err = cli(capsys, "run", protocol, "--store", new, "--headless")
    assert code == 0, err


def test_read_commands_never_create_a_file(pm, tmp_path, capsys):
    missing = tmp_path / "missing.sqlite"
    for command in sorted(READS):
        code, _, err = cli(capsys, *READS[command](missing))
        assert code == 2 and "no store at" in err, (command, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_lock_file_names_are_bounded_whatever_the_run_id_and_store_name(tmp_path):
    from softlab.store.lock import RunLock, lock_path

    store = tmp_path / ("s" * 200 + ".sqlite")
    long_a = "p" * 240 + "-20261218-010203-abcdef"
    long_b = "p" * 240 + "-20261218-010203-abcdeg"
    a, b = RunLock(store, long_a).acquire(), RunLock(store, long_b).acquire()  # no "File name too long"
    try:
        assert a.path.parent == tmp_path and len(a.path.name.encode()) <= 160
        assert a.path != b.path and a.path.exists() and b.path.exists()
    finally:
        a.release()
        b.release()
    assert not a.path.exists()
    # short plain ids keep the readable name
    assert lock_path(tmp_path / "s.sqlite", "demo-20261218-010203-abcdef").name == \
        "s.sqlite.demo-20261218-010203-abcdef.lock"
    assert "/" not in lock_path(tmp_path / "s.sqlite", "a/b").name


def test_a_run_whose_id_is_very_long_runs_and_resumes(pm, protocol, tmp_path):
    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol

    run_id = "p" * 250  # a long protocol name makes a long run id; names are bounded by the schema too
    handle = start_run(load_protocol(protocol, pm=pm), store=tmp_path / "s.sqlite", pm=pm, run_id=run_id)
    assert handle.wait(timeout=60) == "done", handle.reason


def test_the_lock_file_on_a_full_disk_is_one_line_and_nothing_is_left(pm, protocol, tmp_path, capsys, monkeypatch):
    import errno

    import softlab.store.lock as lock_mod

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(lock_mod, "_write_pid", full)
    store = tmp_path / "s.sqlite"
    code, out, err = cli(capsys, "run", protocol, "--store", store, "--headless")
    assert code == 2 and "disk full" in err and ".lock" in err and len(err.strip().splitlines()) == 1
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".lock")]
    monkeypatch.undo()
    code, out, _ = cli(capsys, "runs", "--store", store)
    assert code == 0 and out.strip() == "no runs"  # the run never started: nothing half-written


def test_a_lock_file_that_cannot_be_created_is_one_line(pm, protocol, tmp_path, capsys, monkeypatch):
    import errno

    import softlab.store.lock as lock_mod

    real_open = os.open

    def ro_open(path, flags, *a):
        if str(path).endswith(".lock"):
            raise OSError(errno.EROFS, "Read-only file system")
        return real_open(path, flags, *a)

    monkeypatch.setattr(lock_mod.os, "open", ro_open)
    code, _, err = cli(capsys, "run", protocol, "--store", tmp_path / "s.sqlite", "--headless")
    assert code == 2 and "read-only" in err and ".lock" in err


# -- read-only stores ------------------------------------------------------------------------------------
@pytest.fixture
def read_only_store(monkeypatch):
    """make(path): from now on, SQLite opens ``path`` read-only for writers too, as on a read-only file or
    file system; SQLite itself then refuses every write (SQLITE_READONLY), as root or not."""
    real = sqlite3.connect

    def make(path):
        target = os.path.realpath(path)

        def connect(database, *a, uri=False, **kw):
            if not uri and os.path.realpath(str(database)) == target:
                return real(f"file:{target}?mode=ro", *a, uri=True, **kw)
            return real(database, *a, uri=uri, **kw)

        monkeypatch.setattr(sqlite3, "connect", connect)

    return make


def test_run_and_resume_on_a_read_only_store_are_one_line_and_change_nothing(store_copy, pm, protocol, capsys,
                                                                               read_only_store):
    store, ids = store_copy
    before = digest(store)
    read_only_store(store)
    code, out, err = cli(capsys, "run", protocol, "--store", store, "--headless")
    assert code == 2 and "read-only" in err and str(store) in err and len(err.strip().splitlines()) == 1
    code, out, err = cli(capsys, "resume", ids["stopped"], "--store", store, "--headless")
    assert code == 2 and "read-only" in err and len(err.strip().splitlines()) == 1
    assert digest(store) == before
    assert not [p for p in store.parent.iterdir() if p.name.endswith(".lock")]
    # reading needs no write access
    code, out, _ = cli(capsys, "runs", "--store", store)
    assert code == 0 and ids["done"] in out and ids["stopped"] in out


def test_a_store_that_cannot_be_created_is_one_line(pm, protocol, tmp_path, capsys, monkeypatch):
    real = sqlite3.connect

    def denied(database, *a, **kw):  # what SQLite says for a new file in a directory it may not write
        if str(database).endswith("new.sqlite"):
            raise sqlite3.OperationalError("unable to open database file")
        return real(database, *a, **kw)

    monkeypatch.setattr(sqlite3, "connect", denied)
    code, _, err = cli(capsys, "run", protocol, "--store", tmp_path / "new.sqlite", "--headless")
    assert code == 2 and "cannot open the store" in err and "writable directory" in err


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="root ignores file modes (the read-only tests above use SQLite's own read-only mode)")
def test_a_chmod_read_only_store_and_directory(store_copy, pm, protocol, tmp_path, capsys):  # pragma: no cover
    store, ids = store_copy
    before = digest(store)
    store.chmod(0o444)
    store.parent.chmod(0o555)
    try:
        code, _, err = cli(capsys, "run", protocol, "--store", store, "--headless")
        assert code == 2 and ("read-only" in err or "cannot open" in err)
        code, out, _ = cli(capsys, "show", ids["done"], "--store", store)
        assert code == 0 and ids["done"] in out  # a WAL store in a read-only directory is still readable
    finally:
        store.parent.chmod(0o755)
        store.chmod(0o644)
    assert digest(store) == before


# -- export at its edges -----------------------------------------------------------------------------------
def test_export_never_overwrites_without_force(store_copy, pm, tmp_path, capsys):
    store, ids = store_copy
    a_file = tmp_path / "results.csv"
    a_file.write_text("keep me\n")
    code, _, err = cli(capsys, "export", ids["done"], "--out", a_file, "--store", store)
    assert code == 2 and "existing file, not a directory" in err and a_file.read_text() == "keep me\n"
    code, _, err = cli(capsys, "export", ids["done"], "--out", a_file, "--force", "--store", store)
    assert code == 2 and a_file.read_text() == "keep me\n"  # --force never replaces a file by a directory

    out = tmp_path / "out"
    out.mkdir()
    (out / "trials.csv").write_text("an earlier export\n")
    (out / "notes.txt").write_text("mine\n")
    code, _, err = cli(capsys, "export", ids["done"], "--out", out, "--store", store)
    assert code == 2 and "would overwrite 1 file" in err and "trials.csv" in err and "--force" in err
    assert (out / "trials.csv").read_text() == "an earlier export\n"
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "trials.csv"]  # nothing written
    code, stdout, err = cli(capsys, "export", ids["done"], "--out", out, "--force", "--store", store)
    assert code == 0, err
    assert (out / "trials.csv").read_text().startswith("index,") and (out / "notes.txt").read_text() == "mine\n"


@pytest.mark.parametrize("errno_name, word", [("EACCES", "permission denied"), ("EROFS", "read-only"),
                                               ("ENOSPC", "disk full")])
def test_export_into_a_directory_that_cannot_be_written(errno_name, word, store_copy, pm, tmp_path, capsys,
                                                        monkeypatch):
    import errno

    import pandas as pd

    store, ids = store_copy

    def refuse(self, path, *a, **kw):
        raise OSError(getattr(errno, errno_name), os.strerror(getattr(errno, errno_name)), str(path))

    monkeypatch.setattr(pd.DataFrame, "to_csv", refuse)
    out = tmp_path / "out"
    code, _, err = cli(capsys, "export", ids["done"], "--out", out, "--store", store)
    assert code == 2 and word in err.lower() and str(out / "trials.csv") in err and len(err.strip().splitlines()) == 1


def test_export_whose_directory_cannot_be_made(store_copy, pm, tmp_path, capsys, monkeypatch):
    import errno
    from pathlib import Path

    store, ids = store_copy

    def refuse(self, *a, **kw):
        raise OSError(errno.EROFS, "Read-only file system", str(self))

    monkeypatch.setattr(Path, "mkdir", refuse)
    code, _, err = cli(capsys, "export", ids["done"], "--out", tmp_path / "new" / "out", "--store", store)
    assert code == 2 and "read-only" in err and "export directory" in err


def test_a_wal_store_in_a_directory_that_cannot_be_written_is_read_as_it_is(store_copy, pm, capsys, monkeypatch):
    """Where SQLite cannot make the -shm file beside a WAL store (a read-only directory), readers open the
    file immutable instead of failing."""
    store, ids = store_copy
    real = sqlite3.connect
    tried = []

    def no_shm(database, *a, uri=False, **kw):
        con = real(database, *a, uri=uri, **kw)
        if uri and "mode=ro" in str(database) and "immutable=1" not in str(database):
            tried.append(database)
            con.close()
            return _Unopenable()
        return con

    class _Unopenable:
        def execute(self, *a):
            raise sqlite3.OperationalError("unable to open database file")

        def close(self):
            pass

    monkeypatch.setattr(sqlite3, "connect", no_shm)
    code, out, err = cli(capsys, "show", ids["done"], "--store", store)
    assert code == 0 and ids["done"] in out and tried


@pytest.mark.parametrize("name", ["drop-events", "drop-column", "version-removed", "json-runs-versions"])
def test_run_into_a_damaged_store_is_refused_and_writes_nothing(name, store_copy, pm, protocol, capsys):
    from damage import DAMAGES

    store, ids = store_copy
    DAMAGES[name].apply(store, ids)
    before = digest(store)
    code, out, err = cli(capsys, "run", protocol, "--store", store, "--headless")
    if name == "json-runs-versions":  # a bad row of another run: the store's schema is intact, new runs go in
        assert code == 0, err
        return
    assert code == 2 and "damaged" in err and "does not write into it" in err
    assert digest(store) == before


def test_read_commands_do_not_migrate_an_older_store(store_copy, pm, capsys):
    store, ids = store_copy
    con = sqlite3.connect(store)  # make it a version-1 store: no recorded rig
    con.execute("ALTER TABLE runs DROP COLUMN rig_path")
    con.execute("ALTER TABLE runs DROP COLUMN rig_text")
    con.execute("PRAGMA user_version=1")
    con.commit()
    con.close()
    before = digest(store)
    for args in (["runs"], ["show", ids["done"]], ["show", ids["done"], "--json"]):
        code, out, err = cli(capsys, *args, "--store", store)
        assert code == 0 and ids["done"] in out, err
    assert digest(store) == before
    con = sqlite3.connect(store)
    assert con.execute("PRAGMA user_version").fetchone()[0] == 1


def test_the_longest_protocol_name_into_a_long_store_name_runs(pm, tmp_path, capsys):
    """A 64-character protocol name (the schema's bound) and a 180-character store file name: the lock file's
    name would have been 274 bytes, over the file system's 255."""
    p = tmp_path / "long.yaml"
    p.write_text(fakes_engine.protocol_text(participants=1, reps=1).replace("name: fake-run", "name: " + "n" * 64))
    store = tmp_path / ("s" * 173 + ".sqlite")
    code, out, err = cli(capsys, "run", p, "--store", store, "--headless")
    assert code == 0, err
    code, out, err = cli(capsys, "show", out.strip().splitlines()[0], "--store", store)
    assert code == 0 and "n" * 64 in out


def test_two_writers_opening_one_new_store_at_once_both_get_it(tmp_path):
    """A campaign's thread executor opens one new store from two threads: SQLite refuses the WAL pragma at
    once ("database is locked", no busy handler) while the other holds its lock; connect waits instead."""
    import threading

    from softlab.store.schema import connect

    failures = []
    for i in range(100):
        path = str(tmp_path / f"s{i}.sqlite")
        errs = []

        def open_it():
            try:
                connect(path).close()
            except Exception as exc:  # noqa: BLE001 - any failure is what the test counts
                errs.append(exc)

        threads = [threading.Thread(target=open_it) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        failures.extend(errs)
    assert failures == []

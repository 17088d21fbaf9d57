"""Damaged stores: every read command on every kind of damage says what is damaged, shows what is still
readable, and never prints a traceback; resume refuses a run whose record it cannot trust.

The corpus (tests/store/damage.py) damages copies of one real store, made by
running the fake protocol (a finished run and a stopped, resumable one).
"""

import hashlib
import shutil

import pytest

from damage import DAMAGES
from softlab.cli.app import main

COMMANDS = ("runs", "show", "show-json", "export-csv", "export-parquet", "compare", "monitor", "resume")


def digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _args(command, ids, store, out):
    done = ids["done"]
    return {
        "runs": ["runs"],
        "show": ["show", done],
        "show-json": ["show", done, "--json"],
        "export-csv": ["export", done, "--out", out],
        "export-parquet": ["export", done, "--out", out, "--format", "parquet"],
        "compare": ["compare", done, "--metric", "draw", "--within", "speed"],
        "monitor": ["monitor", done],
        "resume": ["resume", ids["stopped"], "--headless"],
    }[command] + ["--store", str(store)]


@pytest.fixture
def headless_monitor(monkeypatch):
    """`softlab monitor` without a screen: the monitor's data path (its store source) polled twice."""
    import softlab.tui

    seen = {}

    def launch(run_id, store_path=None, participant_view=False, reader=None, control=None):
        from softlab.tui.sources import StoreSource

        src = StoreSource(run_id, store_path, reader=reader)
        docs = src.drain() + src.drain()
        src.windows()
        seen["docs"] = docs
        print(f"monitor: {len(docs)} documents of run {run_id}")
        src.close()

    monkeypatch.setattr(softlab.tui, "launch_monitor", launch)
    return seen


from cli_run import cli


def run_cli(capsys, args):
    return cli(capsys, *args)


def test_the_corpus_is_broad():
    assert len(DAMAGES) >= 30


@pytest.mark.parametrize("name", sorted(DAMAGES))
def test_every_command_on_a_damaged_store(name, pristine_store, tmp_path, pm, capsys, headless_monitor):
    src, ids = pristine_store
    damage = DAMAGES[name]
    store = tmp_path / "damaged.sqlite"
    shutil.copy(src, store)
    damage.apply(store, ids)
    before = digest(store)
    for command in COMMANDS:
        if command == "resume":  # the only writer: on its own copy, checked below
            continue
        out_dir = tmp_path / f"out-{command}"
        code, out, err = run_cli(capsys, _args(command, ids, store, out_dir))
        what = f"{name} / {command}: exit {code}\n{err}"
        assert code in (0, 1, 2), what
        assert "Traceback" not in out + err, what
        if command in damage.hits:
            assert code != 0, what
        if code != 0:
            assert err.startswith("error: ") and str(store) in err, what
            assert any(w in err.lower() for w in damage.words), what
        if code == 1:  # the damage is reported after what could still be read
            assert "damaged" in err and "still readable" in err, what
            if command.startswith("export"):
                assert (out_dir / f"trials.{command.split('-')[1]}").exists(), what
            else:
                assert out.strip(), what
            if command.startswith("show"):
                assert ids["done"] in out, what
        if code == 0:
            assert out.strip(), what
    assert digest(store) == before  # read commands open the store read-only: never a byte changed

    # resume: continues a run whose record is intact, refuses one it cannot trust (and writes nothing)
    code, out, err = run_cli(capsys, _args("resume", ids, store, None))
    what = f"{name} / resume: exit {code}\n{err}"
    assert code in (0, 2) and "Traceback" not in out + err, what
    if "resume" in damage.hits:
        assert code == 2, what
    if code == 2:
        assert digest(store) == before, what
        assert any(w in err.lower() for w in damage.words), what


def test_a_damaged_run_is_refused_by_resume_with_what_is_wrong(store_copy, pm, capsys):
    store, ids = store_copy
    DAMAGES["json-trials-metrics"].apply(store, ids)
    code, out, err = run_cli(capsys, ["resume", ids["stopped"], "--headless", "--store", store])
    assert code == 2
    first = err.splitlines()[0]
    assert f"run {ids['stopped']} cannot be resumed" in first and str(store) in first
    assert "trial 0 attempt 0: its metrics is not valid JSON" in err


def test_show_of_a_damaged_trial_still_shows_the_others(store_copy, pm, capsys):
    import json

    store, ids = store_copy
    DAMAGES["json-trials-metrics"].apply(store, ids)
    code, out, err = run_cli(capsys, ["show", ids["done"], "--json", "--store", store])
    assert code == 1
    s = json.loads(out)
    assert s["counts"]["final"] == 8  # every trial still counted; only trial 0 lost its metrics
    draw = [m for m in s["metrics"] if m["metric"] == "draw"]
    assert sum(m["n"] for m in draw) == 7  # the seven intact trials' metrics, summarised as usual
    assert "trial 0 attempt 0: its metrics is not valid JSON" in err


def test_quick_check_finds_pages_that_queries_do_not_read(store_copy):
    from softlab.store.read import read_store

    store, ids = store_copy
    DAMAGES["chunk-garbage"].apply(store, ids)  # valid SQLite, garbage inside a value: quick_check says ok
    with read_store(store) as r:
        assert r.quick_check() == []
    DAMAGES["trials-root-page"].apply(store, ids)
    with read_store(store) as r:
        assert r.quick_check() or r.damage


def test_a_failure_on_data_from_a_damaged_store_is_reported_as_the_damage(store_copy):
    import typer

    from softlab.errors import SoftlabError
    from softlab.store.guard import StoreDamaged
    from softlab.store.read import read_store

    store, ids = store_copy
    with pytest.raises(ValueError):  # an intact store: an error is what it is (a bug is not hidden)
        with read_store(store) as r:
            r.trial_rows(ids["done"])
            raise ValueError("a bug")
    DAMAGES["json-trials-metrics"].apply(store, ids)
    with pytest.raises(StoreDamaged) as e:
        with read_store(store) as r:
            r.trial_rows(ids["done"])
            raise ValueError("a summary choked on what the store gave it")
    assert e.value.exit_code == 2 and "metrics is not valid JSON" in str(e.value)
    assert "ValueError: a summary choked" in str(e.value)
    with pytest.raises(StoreDamaged) as e:  # a user error on a damaged store: both are said, its exit code kept
        with read_store(store) as r:
            r.trial_rows(ids["done"])
            r.resolve("no-such-run")
    assert "no run 'no-such-run'" in str(e.value) and "damaged" in str(e.value)
    assert isinstance(e.value, SoftlabError) and e.value.exit_code == 2
    with pytest.raises(typer.Exit):  # the CLI's own exits pass through
        with read_store(store) as r:
            r.trial_rows(ids["done"])
            raise typer.Exit(0)

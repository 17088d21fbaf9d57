"""The process entry `softlab.cli.app.entry`: main's exit code kept, the collector frozen for a quick exit, nothing lost."""

from __future__ import annotations

import csv
import gc
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from softlab.cli import app

ROOT = Path(__file__).resolve().parents[1]


def test_entry_keeps_mains_exit_code_and_freezes_the_collector_after_it(monkeypatch):
    calls = []
    monkeypatch.setattr(app, "main", lambda: (calls.append("main"), sys.exit(3)))
    monkeypatch.setattr(gc, "freeze", lambda: calls.append("freeze"))
    with pytest.raises(SystemExit) as exc:
        app.entry()
    assert exc.value.code == 3
    assert calls == ["main", "freeze"]


def test_main_itself_leaves_the_collector_alone(monkeypatch):
    # tests call main() in-process: a frozen collector there would keep every cycle of the whole suite
    frozen = []
    monkeypatch.setattr(gc, "freeze", lambda: frozen.append(1))
    with pytest.raises(SystemExit):
        app.main(["--version"])
    assert not frozen


def test_the_console_script_and_python_m_softlab_go_through_entry():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["softlab"] == "softlab.cli.app:entry"
    assert "entry()" in (ROOT / "softlab" / "__main__.py").read_text()


def test_a_run_and_its_export_through_the_process_entry_lose_nothing(tmp_path):
    store, out = tmp_path / "s.sqlite", tmp_path / "export"
    py = [sys.executable, "-m", "softlab"]
    res = subprocess.run(py + ["run", "protocols/templates/minimal.yaml", "--store", str(store), "--headless"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    run_id = res.stdout.split()[0]
    res = subprocess.run(py + ["export", run_id, "--store", str(store), "--out", str(out)],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    from softlab.store.read import read_store

    with read_store(store) as r:
        assert r.run(run_id)["status"] == "done"
        stored = r.trial_rows(run_id)
    with open(next(out.rglob("trials*.csv")), newline="") as fh:
        exported = list(csv.DictReader(fh))
    assert stored and len(exported) == len(stored)

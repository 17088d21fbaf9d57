"""Fixtures for store tests: the engine fakes as plugins, and a small real store made by running them."""

import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import fakes_engine  # noqa: E402


def fake_pm():
    from softlab.plugins import PluginManager
    import softlab_plugins.criteria.plugin as criteria

    m = PluginManager(load_entry_points=False)
    m.add(fakes_engine, name="fakes_engine")
    m.add(criteria, name="criteria")
    return m


@pytest.fixture
def pm():
    from softlab.plugins import set_plugin_manager

    m = fake_pm()
    set_plugin_manager(m)
    yield m
    set_plugin_manager(None)


def make_store(path: Path, pm) -> dict:
    """A real store with two runs of the fake protocol: "done" (finished) and "stopped" (resumable)."""
    import io

    from softlab.engine.progress import ProgressPrinter
    from softlab.engine.runner import run_protocol, start_run
    from softlab.protocol.loader import load_protocol

    done = path.parent / "done.yaml"
    done.write_text(fakes_engine.protocol_text(participants=2, reps=2))
    stopped = path.parent / "stopped.yaml"
    stopped.write_text(fakes_engine.protocol_text(method_options="{fail_trials: [1]}", policy="pause",
                                                  participants=2, reps=1))
    ids = {"done": run_protocol(done, store=path, pm=pm)}
    # the fault pauses the run; with no operator the progress printer stops it, as `softlab run --headless` does
    printer = ProgressPrinter(stream=io.StringIO())
    handle = start_run(load_protocol(stopped, pm=pm), store=path, pm=pm, observers=[printer])
    printer.handle = handle
    assert handle.wait(timeout=60) == "stopped"
    ids["stopped"] = handle.run_id
    assert not Path(f"{path}-wal").exists()  # every connection closed: the file alone is the store
    return ids


@pytest.fixture(scope="session")
def pristine_store(tmp_path_factory):
    """(path, {"done": id, "stopped": id}) of a store made once per session; copy it before changing it."""
    from softlab.plugins import set_plugin_manager

    m = fake_pm()
    set_plugin_manager(m)
    try:
        path = tmp_path_factory.mktemp("pristine") / "store.sqlite"
        ids = make_store(path, m)
    finally:
        set_plugin_manager(None)
    return path, ids


@pytest.fixture
def store_copy(pristine_store, tmp_path):
    """A private copy of the pristine store: (path, ids)."""
    src, ids = pristine_store
    dst = tmp_path / "copy.sqlite"
    shutil.copy(src, dst)
    return dst, ids

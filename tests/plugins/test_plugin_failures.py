"""A broken plugin leaves the rest working: a misspelt hook, a raising register hook, a raising observer."""

import os
import subprocess
import sys

import pytest

from softlab.hookspecs import hookimpl
from softlab.plugins import PluginManager


class Method:
    name = "good_method"
    summary = "a method of a plugin that works"


class Gripper:
    name = "lab_gripper"
    summary = "a gripper of a plugin that works"


class Misspelt:
    @staticmethod
    @hookimpl
    def register_method(register):  # softlab's hook is register_methods
        register(Method)


class Raising:
    @staticmethod
    @hookimpl
    def register_grippers(register):
        register(Gripper)
        raise RuntimeError("calibration file missing")


class Good:
    @staticmethod
    @hookimpl
    def register_methods(register):
        register(Method)

    @staticmethod
    @hookimpl
    def register_grippers(register):
        register(type("Other", (), {"name": "other_gripper", "summary": "x"}))


def test_a_misspelt_hook_is_reported_with_the_nearest_hook_and_the_plugin_unregistered():
    pm = PluginManager(load_entry_points=False)
    pm.add(Misspelt, name="labplug")
    assert "labplug" in pm.failed
    assert "'register_method'" in pm.failed["labplug"] and "did you mean 'register_methods'" in pm.failed["labplug"]
    assert pm.registry("method").names() == []


def test_a_raising_register_hook_is_recorded_and_the_other_plugins_still_register():
    pm = PluginManager(load_entry_points=False)
    pm.add(Raising, name="broken")
    pm.add(Good, name="good")
    regs = pm.registries  # does not raise
    assert "RuntimeError: calibration file missing" in pm.failed["broken"]
    assert "register_grippers" in pm.failed["broken"]
    # what the broken hook registered before it raised is not half-kept
    assert regs["gripper"].names() == ["other_gripper"]
    assert regs["method"].names() == ["good_method"]


def test_softlab_plugins_shows_the_failures_and_trace_says_what_loads(tmp_path):
    (tmp_path / "labplug.py").write_text(
        "from softlab.hookspecs import hookimpl\n"
        "@hookimpl\n"
        "def register_method(register):\n"
        "    pass\n"
    )
    env = {**os.environ, "PYTHONPATH": str(tmp_path), "SOFTLAB_EXTRA_PLUGINS": "labplug",
           "SOFTLAB_TRACE_PLUGINS": "1"}
    proc = subprocess.run([sys.executable, "-m", "softlab", "plugins"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "warning: plugin 'labplug' failed to load" in proc.stderr
    assert "did you mean 'register_methods'" in proc.stderr
    assert "softlab plugins: labplug: loaded from" in proc.stderr
    assert "registered method 'cooperative_transport'" in proc.stderr
    assert "Traceback" not in proc.stderr


class BrokenObserver:
    @staticmethod
    @hookimpl
    def trial_finished(run, trial, result):
        raise ValueError("observer bug")


class CountingObserver:
    calls: list = []

    @staticmethod
    @hookimpl
    def trial_finished(run, trial, result):
        CountingObserver.calls.append(trial)


@pytest.mark.parametrize("order", ["broken_first", "broken_last"])
def test_a_broken_observer_does_not_silence_the_others(tmp_path, order):
    import fakes_engine
    import softlab_plugins.criteria.plugin as criteria

    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol
    from softlab.store.read import read_store

    pm = PluginManager(load_entry_points=False)
    pm.add(fakes_engine, name="fakes_engine")
    pm.add(criteria, name="criteria")
    pairs = [(BrokenObserver, "broken"), (CountingObserver, "counting")]
    for obj, name in (pairs if order == "broken_first" else pairs[::-1]):
        pm.add(obj, name=name)
    CountingObserver.calls = []
    p = tmp_path / "p.yaml"
    p.write_text(fakes_engine.protocol_text())
    h = start_run(load_protocol(p, pm=pm), store=tmp_path / "s.sqlite", pm=pm)
    assert h.wait(60) == "done"
    with read_store(tmp_path / "s.sqlite") as r:
        errors = r.events(h.run_id, kind="error")
        n = len([t for t in r.trial_rows(h.run_id) if t["final"]])
    assert len(CountingObserver.calls) == n > 0
    assert len(errors) == n and all("plugin 'broken'" in e["message"] for e in errors)

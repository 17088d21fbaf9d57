"""Shared set-up of the reproduce tests: the test chapter's protocol folder, its plugin manager, its subprocess env."""

import os
import sys
from contextlib import contextmanager
from pathlib import Path

import fakes_engine

HERE = Path(__file__).resolve().parent
TESTS = HERE.parent


def protocols(folder: Path, sleep_s: float = 0.0, reps: int = 3) -> Path:
    """The test chapter's two protocols (fake_a, fake_b: 1 participant, speed slow/fast) in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    phases = f"  - name: train\n    cross: [speed]\n    repetitions: {reps}"
    for name, seed in (("a", 7), ("b", 8)):
        text = fakes_engine.protocol_text(method_options=f"{{sleep_s: {sleep_s}}}", participants=1, phases=phases)
        text = text.replace("name: fake-run", f"name: fake-{name}").replace("seed: 7", f"seed: {seed}")
        (folder / f"fake_{name}.yaml").write_text(text)
    return folder


@contextmanager
def plugin_manager():
    """A plugin manager of the fake engine plugins, the test chapter, the criteria and the executors (current)."""
    import fake_thesis
    import softlab_plugins.criteria.plugin as criteria
    import softlab_plugins.executors as executors
    from softlab.plugins import PluginManager, set_plugin_manager

    m = PluginManager(load_entry_points=False)
    m.add(fakes_engine, name="fakes_engine")
    m.add(fake_thesis, name="fake_thesis")
    m.add(criteria, name="criteria")
    m.add(executors, name="executors")
    set_plugin_manager(m)
    try:
        yield m
    finally:
        set_plugin_manager(None)


def env(**extra) -> dict:
    """The environment of a ``softlab reproduce`` subprocess that sees the same plugins (and only them)."""
    e = dict(os.environ)
    e["PYTHONPATH"] = os.pathsep.join([str(TESTS), str(HERE), e.get("PYTHONPATH", "")])
    e["SOFTLAB_PLUGINS"] = "criteria,executors"
    e["SOFTLAB_EXTRA_PLUGINS"] = "fakes_engine,fake_thesis"
    e.update(extra)
    return e


def command(*args) -> list[str]:
    return [sys.executable, "-m", "softlab", "reproduce", "thesis", *map(str, args)]

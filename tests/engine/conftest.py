"""Fixtures for engine tests: a plugin manager holding only the fakes and the built-in criteria."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import fakes_engine  # noqa: E402


@pytest.fixture
def pm():
    from softlab.plugins import PluginManager, set_plugin_manager
    import softlab_plugins.criteria.plugin as criteria

    m = PluginManager(load_entry_points=False)
    m.add(fakes_engine, name="fakes_engine")
    m.add(criteria, name="criteria")
    set_plugin_manager(m)
    fakes_engine.FakeArm.instances.clear()
    fakes_engine.FakeFT.instances.clear()
    yield m
    set_plugin_manager(None)


@pytest.fixture
def write_protocol(tmp_path):
    def make(name="fake.yaml", **kw):
        p = tmp_path / name
        p.write_text(fakes_engine.protocol_text(**kw))
        return p

    return make

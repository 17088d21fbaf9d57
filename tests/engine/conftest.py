"""Fixtures for engine tests: a plugin manager holding only the fakes and the built-in criteria."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import fakes_engine  # noqa: E402
from fake_plugins import fake_plugins  # noqa: E402


@pytest.fixture
def pm():
    with fake_plugins(fakes_engine, "fakes_engine") as m:
        fakes_engine.FakeArm.instances.clear()
        fakes_engine.FakeFT.instances.clear()
        yield m


@pytest.fixture
def write_protocol(tmp_path):
    def make(name="fake.yaml", **kw):
        p = tmp_path / name
        p.write_text(fakes_engine.protocol_text(**kw))
        return p

    return make


@pytest.fixture(autouse=True)
def _reset_hooks():
    yield
    fakes_engine.FakeMethod.on_checkpoint = None


@pytest.fixture
def start(pm, write_protocol, tmp_path):
    """start(**protocol_kw, headless=True, observers=(), seed=None) -> handle (engine running)."""
    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol

    def go(*, headless=True, observers=(), seed=None, store=None, **kw):
        path = write_protocol(**kw)
        loaded = load_protocol(path, pm=pm)
        return start_run(loaded, store=store or tmp_path / "store.sqlite", seed=seed, pm=pm, headless=headless,
                         observers=observers)

    return go

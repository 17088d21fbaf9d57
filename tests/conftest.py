"""Shared test configuration: hermetic stores and plugin managers for every test, and the test order's seed."""

import os

import pytest
from hypothesis import HealthCheck, settings

# `pytest -m fuzz --hypothesis-profile=fuzz` runs the parser fuzzers long (the default run keeps them short)
settings.register_profile("fuzz", max_examples=20_000, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@pytest.fixture(autouse=True, scope="session")
def _plugin_cache_dir(tmp_path_factory):
    # softlab's plugin discovery cache goes to a folder of this session, never the user's ~/.cache
    previous = os.environ.get("SOFTLAB_CACHE_DIR")
    os.environ["SOFTLAB_CACHE_DIR"] = str(tmp_path_factory.mktemp("softlab-cache"))
    yield
    if previous is None:
        os.environ.pop("SOFTLAB_CACHE_DIR", None)
    else:
        os.environ["SOFTLAB_CACHE_DIR"] = previous


@pytest.fixture(autouse=True)
def _hermetic_env(tmp_path, monkeypatch):
    # every test gets its own store; no test writes into the checkout
    monkeypatch.setenv("SOFTLAB_STORE", str(tmp_path / "store.sqlite"))
    yield


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    # pytest-randomly (dev extras) shuffles the tests on every run and prints its seed only in the
    # header, which -q (our addopts) hides: print it last, where a failure's reader looks
    seed = getattr(config.option, "randomly_seed", None)
    if config.pluginmanager.hasplugin("randomly") and isinstance(seed, int):
        terminalreporter.write_line(
            f"test order: random, seed {seed}; rerun with --randomly-seed={seed} to repeat it"
        )

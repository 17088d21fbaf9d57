"""Shared test configuration: hermetic stores and plugin managers for every test."""

import os

import pytest


@pytest.fixture(autouse=True)
def _hermetic_env(tmp_path, monkeypatch):
    # every test gets its own store; no test writes into the checkout
    monkeypatch.setenv("SOFTLAB_STORE", str(tmp_path / "store.sqlite"))
    yield

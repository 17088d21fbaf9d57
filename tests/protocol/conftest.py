"""Fixtures of the protocol tests: a fresh plugin manager holding only the test doubles."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fakes_protocol import fake_plugin_manager  # noqa: E402

from softlab.plugins import set_plugin_manager  # noqa: E402


@pytest.fixture
def pm():
    manager = fake_plugin_manager()
    set_plugin_manager(manager)
    yield manager
    set_plugin_manager(None)


@pytest.fixture
def run_cli(pm, capsys):
    """Run `softlab ARGS...` in-process; returns (exit code, stdout, stderr)."""
    from softlab.cli.app import main

    def run(*args):
        with pytest.raises(SystemExit) as exc:
            main([str(a) for a in args])
        out = capsys.readouterr()
        return exc.value.code, out.out, out.err

    return run

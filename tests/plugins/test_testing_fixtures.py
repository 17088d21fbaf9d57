"""softlab.testing as a plugin author uses it: opt-in fixtures in their own test suite."""

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_fixtures_work_in_an_outside_test_suite(tmp_path):
    """softlab_plugins, softlab_fake_context and softlab_run (a real headless run) in a separate pytest run."""
    shutil.copytree(ROOT / "devices", tmp_path / "devices")
    shutil.copy(ROOT / "protocols" / "templates" / "minimal.yaml", tmp_path / "minimal.yaml")
    (tmp_path / "test_author.py").write_text(textwrap.dedent(
        """
        import pytest
        from softlab.api import Method, TrialResult
        from softlab.hookspecs import hookimpl

        pytest_plugins = ["softlab.testing"]

        class Waits(Method):
            name = "waits"
            summary = "waits a second"
            def run_trial(self, ctx):
                ctx.state("waiting")
                ctx.clock.sleep(1.0)
                ctx.record("signal", [[1.0, 2.0]])
                return TrialResult(success=True, outcome="ok")

        class Plugin:
            @hookimpl
            def register_methods(register):
                register(Waits)

        def test_registry_fixture_is_empty_and_isolated(softlab_plugins):
            assert softlab_plugins.registry("method").names() == []
            softlab_plugins.add(Plugin, name="author")
            assert softlab_plugins.get("method", "waits").cls is Waits

        def test_fake_context_runs_a_method(softlab_fake_context):
            ctx = softlab_fake_context()
            result = Waits().run_trial(ctx)
            assert result.success and ctx.states == ["waiting"]
            assert ctx.clock.now() == pytest.approx(1.0)
            assert "signal" in ctx.recorded

        def test_real_run_through_the_engine(softlab_run):
            run_id, reader = softlab_run("minimal.yaml")
            trials = reader.trials(run_id)
            assert len(trials) == 9 and set(trials["status"]) == {"done"}
        """
    ))
    env = dict(os.environ)
    env.pop("SOFTLAB_STORE", None)
    res = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "test_author.py"],
        cwd=tmp_path, capture_output=True, text=True, env=env, timeout=300,
    )
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-2000:]
    assert "3 passed" in res.stdout

"""Plugins are code: nothing is imported from the current directory implicitly."""

import os
import subprocess
import sys

import pytest


def _python_m_softlab(cwd, *args, env_extra=None):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONSAFEPATH")}
    env.update(env_extra or {})
    return subprocess.run([sys.executable, "-m", "softlab", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=120)


def test_an_extra_plugin_is_not_imported_from_the_current_directory(tmp_path):
    marker = tmp_path / "ran"
    (tmp_path / "labplugin.py").write_text(f"open({str(marker)!r}, 'w').write('x')\n")
    proc = _python_m_softlab(tmp_path, "plugins", env_extra={"SOFTLAB_EXTRA_PLUGINS": "labplugin"})
    assert not marker.exists(), "a module in the current directory ran"
    assert "labplugin" in proc.stderr + proc.stdout  # reported as not loadable, not silently dropped


def test_an_extra_plugin_on_an_explicit_path_still_loads(tmp_path):
    lib = tmp_path / "lib"
    lib.mkdir()
    marker = tmp_path / "ran"
    (lib / "labplugin.py").write_text(f"open({str(marker)!r}, 'w').write('x')\n")
    _python_m_softlab(tmp_path, "plugins", env_extra={"SOFTLAB_EXTRA_PLUGINS": "labplugin",
                                                      "PYTHONPATH": str(lib)})
    assert marker.exists()


@pytest.mark.parametrize("shadowed", ["typer", "pluggy"])
def test_a_file_named_like_a_dependency_in_the_current_directory_does_not_run(tmp_path, shadowed):
    (tmp_path / f"{shadowed}.py").write_text("raise SystemExit('the shadowing module ran')\n")
    proc = _python_m_softlab(tmp_path, "plugins")
    assert proc.returncode == 0, proc.stderr
    assert "shadowing module ran" not in proc.stderr

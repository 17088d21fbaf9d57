"""`softlab plugins` and `softlab --help` through the real CLI."""

import json
import subprocess
import sys

import pytest

from softlab.cli.app import main


from cli_run import cli as run_cli


def test_plugins_json_lists_every_field(capsys):
    code, out, _ = run_cli(capsys, "plugins", "--json")
    assert code == 0
    doc = json.loads(out)
    assert {"plugins", "failed", "commands"} <= set(doc)
    for item in doc["plugins"]:
        assert {"kind", "name", "summary", "version", "origin", "options"} <= set(item)
    names = {c["name"] for c in doc["commands"]}
    assert {"contact", "cs", "hand"} <= names


def test_unknown_kind_is_exit_2_with_hint(capsys):
    code, _, err = run_cli(capsys, "plugins", "--kind", "grippr")
    assert code == 2
    assert "did you mean 'gripper'" in err
    assert "Traceback" not in err


def test_help_lists_plugin_groups_without_importing_plugins():
    """`softlab --help` shows plugin command groups, with no plugin module imported."""
    code = (
        "import sys; from softlab.cli.app import main\n"
        "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
        "heavy = [m for m in ('torch','mujoco','textual','pandas','matplotlib','scipy','pydantic') if m in sys.modules]\n"
        "plug = [m for m in sys.modules if m.startswith('softlab_plugins.')]\n"
        "print('HEAVY', heavy); print('PLUG', plug)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert "Plugin commands" in res.stdout
    for name in ("contact", "cs", "hand"):
        assert f"\n  {name} " in res.stdout
    assert "HEAVY []" in res.stdout
    assert "PLUG []" in res.stdout


def test_python_m_softlab_works():
    res = subprocess.run([sys.executable, "-m", "softlab", "--version"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and res.stdout.startswith("softlab ")


def test_kind_filter_leaves_out_command_groups(capsys):
    """`--kind sensor` lists sensors only; the command groups show with no kind or `--kind command`."""
    code, out, _ = run_cli(capsys, "plugins", "--kind", "sensor")
    assert code == 0
    assert "sensors:" in out
    assert "command groups" not in out and "softlab cs" not in out
    code, out, _ = run_cli(capsys, "plugins", "--kind", "command")
    assert code == 0
    assert "command groups:" in out and "softlab cs" in out
    assert "sensors:" not in out

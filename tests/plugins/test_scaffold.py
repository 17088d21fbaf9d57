"""`softlab plugins new`: every kind scaffolds a package whose own test passes, and an install registers it."""

import json
import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from softlab.errors import SoftlabError
from softlab.plugins import KINDS
from softlab.scaffold import scaffold


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_scaffolded_package_passes_its_own_test(kind, tmp_path):
    target = scaffold(kind, f"lab_{kind}", tmp_path)
    assert (target / "pyproject.toml").read_text().count(f'lab_{kind} = "softlab_lab_{kind}.plugin"') == 1
    env = dict(os.environ, PYTHONPATH=str(target / "src"))
    res = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(target / "tests")],
        capture_output=True, text=True, env=env, cwd=target, timeout=120,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    assert "passed" in res.stdout


def test_bad_names_and_existing_folders_are_refused(tmp_path):
    with pytest.raises(SoftlabError, match="not a valid plugin name"):
        scaffold("gripper", "Bad-Name", tmp_path)
    with pytest.raises(SoftlabError, match="unknown plugin kind"):
        scaffold("grippr", "ok_name", tmp_path)
    scaffold("gripper", "ok_name", tmp_path)
    with pytest.raises(SoftlabError, match="already exists"):
        scaffold("gripper", "ok_name", tmp_path)
    scaffold("gripper", "ok_name", tmp_path, force=True)


@pytest.mark.slow
def test_editable_install_registers_the_plugin(tmp_path):
    """pip install -e of the scaffold into a fresh venv that sees softlab: `softlab plugins` lists it."""
    target = scaffold("gripper", "lab_gripper", tmp_path)
    venv = tmp_path / "venv"
    # without its own pip and setuptools, the new venv uses this environment's (through the .pth below)
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    vpy = venv / "bin" / "python"
    site = subprocess.run(
        [str(vpy), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True, text=True, check=True,
    ).stdout.strip()
    # let the new venv see this environment's packages (softlab and its dependencies)
    Path(site, "outer.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    res = subprocess.run(
        [str(vpy), "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", "-e", str(target)],
        capture_output=True, text=True, timeout=300,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    env = dict(os.environ, SOFTLAB_PLUGINS="lab_gripper")
    res = subprocess.run(
        [str(vpy), "-m", "softlab", "plugins", "--json"], capture_output=True, text=True, env=env, timeout=120
    )
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    [item] = [p for p in doc["plugins"] if p["name"] == "lab_gripper"]
    assert item["kind"] == "gripper" and item["origin"] == "softlab-lab-gripper" and item["version"] == "0.1.0"
    assert "max_opening" in item["options"]["properties"]

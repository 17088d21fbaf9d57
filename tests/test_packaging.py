"""Packaging: plugins/ ships as softlab_plugins in a regular install and an editable one."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", str(out), str(ROOT)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    if proc.returncode != 0:
        pytest.fail(f"pip wheel failed:\n{proc.stdout}\n{proc.stderr}")
    (whl,) = out.glob("softlab-*.whl")
    return whl


def test_wheel_carries_softlab_plugins_and_no_bare_plugins(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names}
    assert "softlab_plugins" in tops and "softlab" in tops
    assert "plugins" not in tops
    assert "softlab_plugins/methods/cooperative_grasp/contact.py" in names
    entry_points = next(n for n in names if n.endswith("entry_points.txt"))
    text = zipfile.ZipFile(wheel).read(entry_points).decode()
    assert "softlab_plugins.methods.cooperative_grasp.plugin" in text


def test_regular_install_imports_from_the_installed_copy(wheel, tmp_path):
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(wheel)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    code = (
        "import sys; sys.path.insert(0, sys.argv[1]);"
        "import softlab_plugins.criteria.plugin as m, softlab_plugins;"
        "print(softlab_plugins.__file__)"
    )
    # run from an empty directory so the checkout cannot be imported by accident
    proc = subprocess.run(
        [sys.executable, "-c", code, str(target)], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().startswith(str(target))


def test_editable_install_maps_softlab_plugins_to_plugins_dir(tmp_path):
    """The project's own venv is an editable install (scripts/setup.sh)."""
    code = "import softlab_plugins.methods.closure_signature.model as m; print(m.__file__)"
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert Path(proc.stdout.strip()) == ROOT / "plugins" / "methods" / "closure_signature" / "model.py"

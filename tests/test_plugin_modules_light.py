"""The built-in plugins' entry-point modules stay light: a command loads them (through the discovery cache, only
those whose hooks it calls; on a cache miss all of them), so none may bring numpy, torch, mujoco, pandas, scipy
or matplotlib along at import time — each of those costs more than the whole command should (bench_commands.py)."""

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numpy", "torch", "mujoco", "pandas", "scipy", "matplotlib")


def test_every_builtin_plugin_module_imports_without_heavy_packages():
    eps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"]["softlab"]
    modules = sorted({v.split(":")[0] for v in eps.values()})
    assert len(modules) >= 5
    code = ("import sys\n" + "".join(f"import {m}\n" for m in modules)
            + f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "", f"importing the plugin modules imported: {res.stdout.strip()}"


def test_the_modules_of_every_registered_class_import_without_heavy_packages(tmp_path):
    """`softlab validate` imports the module of each device, world, method, metric and criterion a protocol
    names, to check its options; numpy and the rest are bound there with softlab.lazyimport and imported by
    the methods that compute. Each module is imported on its own, so a culprit is named, not just found."""
    from softlab.plugins import get_plugin_manager

    pm = get_plugin_manager()
    modules = sorted({item.cls.__module__ for item in pm.all()})
    modules = [m for m in modules if m.startswith("softlab_plugins.")]
    assert len(modules) >= 20, modules
    code = ("import importlib, sys\nheavy = " + repr(HEAVY) + "\nbad = []\nfor m in sys.argv[1:]:\n"
            "    importlib.import_module(m)\n"
            "    got = [h for h in heavy if h in sys.modules]\n"
            "    if got:\n        bad.append(f'{m}: {got}')\n        break\n"
            "print('; '.join(bad))\n")
    res = subprocess.run([sys.executable, "-c", code, *modules], capture_output=True, text=True, cwd=ROOT,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "", f"the first module that brought a heavy package: {res.stdout.strip()}"

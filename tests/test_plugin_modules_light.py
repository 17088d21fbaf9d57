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

"""Only softlab.tui imports textual, and only when the UI starts: importing the core, the CLI, the engine,
the store and softlab.tui itself, and running `softlab --help`, leave textual out of sys.modules."""

import json
import subprocess
import sys

CHECK = r"""
import importlib, json, pkgutil, sys, io, contextlib
import softlab, softlab.cli.app, softlab.engine, softlab.store, softlab.tui
mods = []
for pkg in (softlab.engine, softlab.store):
    for info in pkgutil.iter_modules(pkg.__path__, pkg.__name__ + "."):
        importlib.import_module(info.name)
        mods.append(info.name)
from softlab.cli.app import main
out = io.StringIO()
with contextlib.redirect_stdout(out):
    try:
        main(["--help"])
    except SystemExit as exc:
        code = exc.code
print(json.dumps({"code": code, "help": out.getvalue(), "modules": mods,
                  "textual": sorted(m for m in sys.modules if m == "textual" or m.startswith("textual."))}))
"""


def test_textual_is_not_imported_outside_the_ui():
    proc = subprocess.run([sys.executable, "-c", CHECK], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["code"] == 0
    assert "monitor" in result["help"]
    assert "softlab.engine.runner" in result["modules"] and "softlab.store.read" in result["modules"]
    assert result["textual"] == []


def test_the_app_does_import_textual():
    """The counter-check: the same probe sees textual once the app module is imported."""
    code = "import sys, softlab.tui.app; print('textual' in sys.modules)"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.stdout.strip() == "True", proc.stderr

"""softlab.lazyimport: a module imported at first use, whole for every thread, and numpy-free protocol validation.

Each case runs in a fresh interpreter (this one has numpy imported already). The slow module below sleeps in
the middle of its import: a second thread that touches the stand-in then must wait for the whole module, not
find it half made (what importlib.util.LazyLoader does on Python 3.11).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(code: str, tmp_path: Path) -> str:
    (tmp_path / "slowmod.py").write_text(textwrap.dedent("""
        import time
        FIRST = 1
        time.sleep(0.3)  # a thread that reads LAST before this ends would fail, were the module half made
        LAST = 2
        def where():
            return __name__
    """))
    res = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                         cwd=tmp_path, timeout=120, env={"PYTHONPATH": f"{tmp_path}:{ROOT}", "PATH": "/usr/bin:/bin"})
    assert res.returncode == 0, res.stderr
    return res.stdout.strip()


def test_the_module_is_imported_at_first_attribute_and_its_names_are_its_own(tmp_path):
    out = run("""
        import sys
        from softlab.lazyimport import module
        m = module("slowmod")
        before = "slowmod" in sys.modules
        r = repr(m)
        value = m.LAST
        import slowmod
        print(before, "not imported yet" in r, value, m.where is slowmod.where, m.FIRST, "slowmod" in vars(m))
        print(module("slowmod") is slowmod)  # once imported, the module itself
        import types
        print(type(m) is types.ModuleType, m.FIRST)  # a plain module after its first use: plain lookups
    """, tmp_path)
    assert out.splitlines() == ["False True 2 True 1 False", "True", "True 1"]


def test_two_threads_touching_it_at_once_both_get_the_whole_module(tmp_path):
    out = run("""
        import threading
        from softlab.lazyimport import module
        m = module("slowmod")
        got, errors = [], []
        def touch():
            try:
                got.append(m.LAST)
            except Exception as exc:
                errors.append(repr(exc))
        threads = [threading.Thread(target=touch) for _ in range(4)]
        for t in threads: t.start()
        for t in threads: t.join()
        print(sorted(got), errors)
    """, tmp_path)
    assert out == "[2, 2, 2, 2] []"


def test_a_missing_name_is_an_attribute_error_and_dunder_probes_import_nothing(tmp_path):
    out = run("""
        import copy, sys
        from softlab.lazyimport import module
        m = module("slowmod")
        print(hasattr(m, "__wrapped__"), "slowmod" in sys.modules)
        try:
            m.nothing_here
        except AttributeError:
            print("AttributeError", "slowmod" in sys.modules)
    """, tmp_path)
    assert out.splitlines() == ["False False", "AttributeError True"]


def test_a_submodule_the_module_hands_out_on_demand_is_kept_after_its_first_use(tmp_path):
    # numpy makes np.random, np.fft ... in its own __getattr__ (PEP 562); copied into the stand-in, that function
    # would be called for every later np.random, by-passing the stand-in, which then never keeps the submodule
    pkg = tmp_path / "ondemand"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(
        "import importlib\nCALLS = []\nPLAIN = 1\n"
        "def __getattr__(name):\n    CALLS.append(name)\n"
        "    if name == 'sub':\n        return importlib.import_module('ondemand.sub')\n"
        "    raise AttributeError(name)\n")
    (pkg / "sub.py").write_text("VALUE = 7\n")
    out = run("""
        from softlab.lazyimport import module
        import importlib
        m = module("ondemand")
        first = m.PLAIN
        a = m.sub
        b = m.sub
        real = importlib.import_module("ondemand")
        print(first, a.VALUE, a is b is importlib.import_module("ondemand.sub"), "sub" in vars(m), real.CALLS)
        try:
            m.missing
        except AttributeError:
            print("AttributeError")
    """, tmp_path)
    assert out.splitlines() == ["1 7 True True ['sub']", "AttributeError"]


def test_validating_every_chapters_protocol_imports_no_numpy(tmp_path):
    """The thesis protocols' devices, worlds, methods and metrics are checked from their classes' modules, none
    of which needs numpy to be defined (bench_commands.py measures what that saves). All of protocols/*.yaml in
    one process: what one of them imports, the process keeps."""
    files = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "protocols").glob("ch*.yaml"))
    assert len(files) >= 15 and "protocols/ch4_characterization.yaml" in files
    code = (
        "import sys, runpy\n"
        f"sys.argv = ['softlab', 'validate', *{files!r}]\ncode = 0\n"
        "try:\n    runpy.run_module('softlab', run_name='__main__')\nexcept SystemExit as e:\n    code = e.code\n"
        "print('numpy' in sys.modules, code)\n"
    )
    env = {"PATH": "/usr/bin:/bin", "SOFTLAB_CACHE_DIR": str(tmp_path / "cache"), "HOME": str(tmp_path)}
    first = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300,
                           env=env)
    assert first.returncode == 0, first.stderr
    again = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300,
                           env=env)
    assert again.returncode == 0, again.stderr
    # the first run builds the discovery cache (every plugin imported); the second uses it, as a user's does
    assert again.stdout.strip().splitlines()[-1] == "False 0", again.stdout

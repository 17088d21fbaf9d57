"""Every benchmark runs on a plain install: nothing it imports needs pytest.

A benchmark is run by users without the dev extras, so for each file under
benchmarks/ a fresh interpreter with pytest made unimportable
(``sys.modules["pytest"] = None``) imports the benchmark module and then every
module the file imports anywhere, including the imports inside functions
(which is where benchmarks keep their heavy or optional ones). A module that
is not installed at all is reported separately: only the benchmark-only
comparisons (bluesky, ophyd, roslibpy, magpylib) may be missing.
"""

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = sorted((ROOT / "benchmarks").glob("bench_*.py"))
#: what benchmarks compare against, installed apart (never softlab dependencies), absent from a plain install
OPTIONAL = {"bluesky", "ophyd", "roslibpy", "magpylib", "textual_plotext"}

PROBE = r"""
import importlib, json, sys
sys.modules["pytest"] = None  # a plain install: any import of pytest fails
sys.path.insert(0, sys.argv[1])
out = {"missing": [], "failed": []}
for name in [sys.argv[2]] + json.loads(sys.argv[3]):
    try:
        importlib.import_module(name)
    except ModuleNotFoundError as exc:
        (out["failed"] if exc.name == "pytest" else out["missing"]).append([name, str(exc)])
    except ImportError as exc:
        out["failed"].append([name, str(exc)])
print(json.dumps(out))
"""


def imported_modules(path: Path) -> list[str]:
    """Every absolute module a file imports, at top level or inside functions."""
    names: list[str] = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.append(node.module)
    return sorted(set(names) - {"__future__"})


def test_the_probe_sees_pytest_and_function_level_imports(tmp_path):
    """The check can fail: a benchmark importing pytest inside a function is caught."""
    bad = tmp_path / "bench_bad.py"
    bad.write_text("def main():\n    from softlab.store import codec\n    import pytest\n")
    assert imported_modules(bad) == ["pytest", "softlab.store"]
    out = _probe(bad)
    assert [n for n, _ in out["failed"]] == ["pytest"]


def _probe(path: Path) -> dict:
    res = subprocess.run(
        [sys.executable, "-c", PROBE, str(path.parent), path.stem, json.dumps(imported_modules(path))],
        capture_output=True, text=True, timeout=300, cwd=ROOT,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_there_are_benchmarks():
    assert len(BENCHMARKS) >= 10


@pytest.mark.parametrize("path", BENCHMARKS, ids=lambda p: p.name)
def test_benchmark_imports_without_pytest(path):
    out = _probe(path)
    assert not out["failed"], f"benchmarks/{path.name} needs pytest: {out['failed']}"
    missing = [n for n, _ in out["missing"] if n.split(".")[0] not in OPTIONAL]
    assert not missing, f"benchmarks/{path.name} imports modules a plain install lacks: {out['missing']}"

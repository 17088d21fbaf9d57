"""The commands a user waits for, each against `python -c "import typer"`, side by side in one run.

Each command is a fresh process (as a user starts it), run ``--runs`` times
interleaved with the others and with the baseline, so the machine's load
hits them alike; the script prints each one's median (and range) and its
ratio to the baseline's median. Goal: within 2.5× ``import typer`` for
every command that does not simulate or compute at length (``hand
manipulability`` searches a posture: it is listed, with no goal).

- ``softlab plugins``: the installed plugins' classes;
- ``softlab validate protocols/ch1_exp1_softhand.yaml`` (ch. 1's tabletop grasps: a Sawyer arm, the
  SoftHand, a depth camera, an F/T sensor, the tabletop world and method);
- ``softlab validate protocols/ch4_characterization.yaml``, and the same
  through ``main()`` rather than the process entry, so with the interpreter's
  last garbage collection at exit (a reference: what ``entry``'s
  ``gc.freeze()`` saves);
- ``softlab contact pressure --wrench 0,0,10,0,0,0`` (Eq. 4.9 at the plate's corners);
- ``softlab show RUN`` of a small run recorded first (protocols/templates/minimal.yaml, sim);
- ``softlab hand manipulability`` (a FingerPen posture search; a computation, no goal).

Before timing, each command runs once (file cache, plugin discovery cache,
Python's bytecode cache: the commands run with ``PYTHONDONTWRITEBYTECODE``
unset, as on a user's machine, where a module is compiled once, not at every
start). The floor lines are references, with no goal: ``import typer,
pydantic, yaml`` is what any command that validates a protocol imports at
least; since ``import pydantic`` defers its model machinery to first use,
the second also builds one one-field pydantic model and validates one value
with it (the least any command that validates with pydantic costs), and the
third imports softlab's protocol schema (its pydantic models) and validates
one minimal protocol with it, no plugin, no file (the least ``validate``
costs). These two end as softlab's process entry does (``gc.freeze()``, a
quick exit).
With ``--importtime`` it also prints, per command, the slowest top-level
imports (``python -X importtime``).

    python benchmarks/bench_commands.py [--runs 7] [--importtime]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOAL = 2.5
# `import pydantic` defers BaseModel's machinery to first use: the least any pydantic validation costs, and
# the least softlab's protocol language costs; both end as softlab's process entry does (gc.freeze, a quick exit)
ONE_MODEL = ("import gc, typer, yaml\nfrom pydantic import BaseModel\n"
             "class M(BaseModel):\n    x: int\nM.model_validate({'x': 1})\ngc.freeze()")
SCHEMA = ("import gc, typer, yaml\nfrom softlab.protocol.schema import Protocol\n"
          "Protocol.model_validate({'format': 1, 'name': 'n', 'rig': {'devices': {}}, 'method': {'plugin': 'm'},"
          " 'phases': [{'name': 'p', 'repetitions': 1}]})\ngc.freeze()")
# a user's Python writes bytecode caches; a shell that forbids them would recompile every module at every start
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=ENV)
    dt = time.perf_counter() - t0
    if res.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[2:])} failed ({res.returncode}): {res.stderr[-1500:]}")
    return dt


def top_imports(cmd: list[str], n: int = 6) -> list[tuple[int, str]]:
    res = subprocess.run([cmd[0], "-X", "importtime", *cmd[1:]], capture_output=True, text=True, cwd=ROOT, env=ENV)
    out = []
    for line in res.stderr.splitlines():
        parts = line.split("|")
        if len(parts) == 3 and parts[2].startswith(" ") and not parts[2].startswith("  "):
            try:
                out.append((int(parts[1]), parts[2].strip()))
            except ValueError:
                pass
    return sorted(out, reverse=True)[:n]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=7, help="interleaved runs of each command")
    ap.add_argument("--importtime", action="store_true", help="also print each command's slowest imports")
    ap.add_argument("--no-hand", action="store_true", help="leave out `hand manipulability` (seconds a run)")
    a = ap.parse_args()
    py = sys.executable
    tmp = Path(tempfile.mkdtemp(prefix="softlab-bench-"))
    try:
        store = tmp / "store.sqlite"
        rec = subprocess.run([py, "-m", "softlab", "run", "protocols/templates/minimal.yaml", "--store", str(store),
                              "--headless"], capture_output=True, text=True, cwd=ROOT, env=ENV)
        if rec.returncode != 0:
            raise SystemExit(f"could not record a run to show: {rec.stderr[-1500:]}")
        runs = subprocess.run([py, "-m", "softlab", "runs", "--store", str(store)], capture_output=True, text=True,
                              cwd=ROOT, check=True)
        run_id = runs.stdout.splitlines()[1].split()[0]
        cmds: dict[str, tuple[list[str], bool]] = {
            "python -c 'import typer'": ([py, "-c", "import typer"], False),
            "floor: import typer, pydantic, yaml": ([py, "-c", "import typer, pydantic, yaml"], False),
            "floor: + one pydantic model built, used": ([py, "-c", ONE_MODEL], False),
            "floor: + the protocol schema, one protocol": ([py, "-c", SCHEMA], False),
            "softlab plugins": ([py, "-m", "softlab", "plugins"], True),
            "softlab validate (ch4 characterization)": (
                [py, "-m", "softlab", "validate", "protocols/ch4_characterization.yaml"], True),
            "softlab validate (ch1 exp1, tabletop)": (
                [py, "-m", "softlab", "validate", "protocols/ch1_exp1_softhand.yaml"], True),
            "validate, teardown's collection kept": (
                [py, "-c", "from softlab.cli.app import main; main()", "validate",
                 "protocols/ch4_characterization.yaml"], False),
            "softlab contact pressure": ([py, "-m", "softlab", "contact", "pressure", "--wrench", "0,0,10,0,0,0"],
                                         True),
            "softlab show RUN": ([py, "-m", "softlab", "show", run_id, "--store", str(store)], True),
        }
        if not a.no_hand:
            cmds["softlab hand manipulability"] = ([py, "-m", "softlab", "hand", "manipulability"], False)
        for cmd, _ in cmds.values():  # warm the file cache and softlab's plugin discovery cache
            timed(cmd)
        times: dict[str, list[float]] = {k: [] for k in cmds}
        for _ in range(a.runs):  # interleaved, so drift hits every command alike
            for k, (cmd, _) in cmds.items():
                times[k].append(timed(cmd))
        base = statistics.median(times["python -c 'import typer'"])
        print(f"{a.runs} interleaved runs each; ratio = median / median of `python -c 'import typer'`")
        met_all = True
        for k, (cmd, goal) in cmds.items():
            med = statistics.median(times[k])
            ratio = med / base
            verdict = ""
            if goal:
                verdict = f"  goal ≤ {GOAL}×: {'met' if ratio <= GOAL else 'NOT met'}"
                met_all &= ratio <= GOAL
            elif k.startswith(("floor", "validate,")):
                verdict = "  (a reference: no goal)"
            elif k != "python -c 'import typer'":
                verdict = "  (computes: no goal)"
            print(f"{k:<42} median {med * 1000:7.0f} ms (range {min(times[k]) * 1000:.0f}–"
                  f"{max(times[k]) * 1000:.0f})  {ratio:5.2f}×{verdict}")
            if a.importtime and k.startswith("softlab"):
                tops = ", ".join(f"{name} {us / 1000:.0f}" for us, name in top_imports(cmd))
                print(f"    slowest imports (ms): {tops}")
        print(f"every command without a computation within {GOAL}×: {'yes' if met_all else 'no'}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Benchmark: peak memory of validate, plan, run, resume and show against the size of the schedule.

Run: ``python benchmarks/bench_big_schedule.py`` (``--quick``: the two smaller
sizes only; ``--root DIR``: run the commands of another checkout of softlab,
e.g. a ``git worktree`` of an older commit, for a before/after table). The same fingerpen design (16 cells on the ch5 touchscreen rig,
virtual participants) is written with 10 000, 100 000 and 960 000 trials
(participants x repetitions: 25 x 25, 125 x 50, 1000 x 60). Each command runs
as its own process and its peak resident memory (``ru_maxrss`` of the child)
is printed side by side:

- ``validate FILE`` and ``plan FILE > /dev/null`` (the whole table streamed);
- ``run FILE --store S``: the start of a run (the schedule expanded and
  written to the store), stopped with SIGTERM after its first trial line;
- ``resume RUN --store S``: the schedule read back from the store, stopped
  the same way;
- ``show RUN --store S``.

The figure that matters is the last line: memory at 960 000 trials over memory
at 10 000 (1.0 would be memory independent of the schedule's size).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIZES = [(25, 25), (125, 50), (1000, 60)]  # participants, repetitions: x 16 cells = 10k, 100k, 960k trials

PROTOCOL = """format: 1
name: big
rig: ch5_touchscreen
method:
  plugin: fingerpen_study
  options: {{figure: triangle}}
variables:
  posture: {{levels: [fingerpen, freefinger]}}
  size: {{levels: [a, b, c, d]}}
  speed: {{levels: [s1, s2]}}
participants: {{count: {participants}}}
phases:
  - name: test
    cross: [posture, size, speed]
    repetitions: {repetitions}
"""


def _softlab(*args: str) -> list[str]:
    return [sys.executable, "-m", "softlab", *args]


def _paths() -> list[str]:
    """PYTHONPATH for the commands: the checkout, and its plugins as softlab_plugins when it is not this one."""
    root = _root()
    if root == ROOT:
        return [str(ROOT)]
    shim = Path(os.environ["SOFTLAB_BENCH_TMP"]) / "shim"  # inside main()'s temporary directory
    shim.mkdir(exist_ok=True)
    link = shim / "softlab_plugins"
    if not link.exists():
        link.symlink_to(root / "plugins", target_is_directory=True)
    return [str(root), str(shim)]


ARGS = None  # main()'s parsed arguments


def _root() -> Path:
    return Path(ARGS.root).resolve() if ARGS is not None and ARGS.root else ROOT


def peak(cmd: list[str], cwd: Path, *, stdout=subprocess.DEVNULL,
         stop_after_first_trial: bool = False) -> tuple[float, float, str]:
    """(peak RSS in MiB, wall seconds, the stderr text) of one command run to its end."""
    t0 = time.perf_counter()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(_paths())}
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=stdout, stderr=subprocess.PIPE, text=True, env=env)
    err: list[str] = []
    assert proc.stderr is not None
    for line in proc.stderr:
        err.append(line)
        if stop_after_first_trial and line.lstrip().startswith("["):
            # SIGTERM, which softlab turns into a stop like Ctrl-C (a shell's background job ignores SIGINT)
            proc.send_signal(signal.SIGTERM)
            stop_after_first_trial = False
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return usage.ru_maxrss / 1024.0, time.perf_counter() - t0, "".join(err)


def measure(tmp: Path, participants: int, repetitions: int) -> dict:
    path = tmp / f"big_{participants}x{repetitions}.yaml"
    path.write_text(PROTOCOL.format(participants=participants, repetitions=repetitions))
    store = tmp / f"store_{participants}x{repetitions}.sqlite"
    out: dict = {"trials": participants * repetitions * 16}
    out["validate"] = peak(_softlab("validate", str(path)), tmp)
    with open(os.devnull, "w") as devnull:
        out["plan"] = peak(_softlab("plan", str(path)), tmp, stdout=devnull)
    out["run"] = peak(_softlab("run", str(path), "--store", str(store)), tmp, stop_after_first_trial=True)
    run_id = next((w.rstrip(":") for line in out["run"][2].splitlines() for w in line.split()[1:2]
                   if line.startswith("run ")), None)
    if run_id is None:
        raise SystemExit("no run id in the run's output:\n" + out["run"][2])
    out["resume"] = peak(_softlab("resume", run_id, "--store", str(store)), tmp, stop_after_first_trial=True)
    out["show"] = peak(_softlab("show", run_id, "--store", str(store)), tmp)
    out["store_mib"] = sum(p.stat().st_size for p in tmp.glob(store.name + "*")) / 2**20
    return out


def main() -> None:
    import argparse

    global ARGS
    ap = argparse.ArgumentParser(description="Peak memory of validate, plan, run, resume and show at 10k, 100k "
                                             "and 960k trials.")
    ap.add_argument("--quick", action="store_true", help="the two smaller sizes only")
    ap.add_argument("--root", help="run the commands of this checkout of softlab (e.g. a worktree of an old commit)")
    ARGS = ap.parse_args()
    sizes = SIZES[:2] if ARGS.quick else SIZES
    commands = ("validate", "plan", "run", "resume", "show")
    print("Peak resident memory (MiB) and wall time (s) by schedule size; fingerpen design, 16 cells"
          + (f"; softlab from {_root()}" if _root() != ROOT else ""))
    print(f"{'trials':>8}  " + "  ".join(f"{c:>15}" for c in commands) + f"  {'store MiB':>9}")
    rows = []
    with tempfile.TemporaryDirectory() as d:
        os.environ["SOFTLAB_BENCH_TMP"] = d
        for participants, repetitions in sizes:
            r = measure(Path(d), participants, repetitions)
            rows.append(r)
            print(f"{r['trials']:>8}  " + "  ".join(f"{r[c][0]:7.0f} ({r[c][1]:5.1f})" for c in commands)
                  + f"  {r['store_mib']:9.0f}", flush=True)
    first, last = rows[0], rows[-1]
    print(f"{'ratio':>8}  " + "  ".join(f"{last[c][0] / first[c][0]:15.2f}" for c in commands)
          + f"   memory at {last['trials']} trials / at {first['trials']}")


if __name__ == "__main__":
    main()

"""Start-up of `softlab --help` against a bare `python -c "import typer"`, side by side in one run.

Goal: `softlab --help` under 0.3 s, with torch, mujoco, textual, pandas and
matplotlib never imported on that path (checked with `python -X importtime`).
Prints both medians and their ratio.

    python benchmarks/bench_startup.py [--runs 15]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

HEAVY = ("torch", "mujoco", "textual", "pandas", "matplotlib", "scipy", "pytorch_kinematics")


def timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=15)
    args = ap.parse_args()
    help_cmd = [sys.executable, "-m", "softlab", "--help"]
    bare_cmd = [sys.executable, "-c", "import typer"]
    timed(help_cmd), timed(bare_cmd)  # warm the file cache
    a, b = [], []
    for _ in range(args.runs):  # interleaved, so drift hits both alike
        a.append(timed(help_cmd))
        b.append(timed(bare_cmd))
    ma, mb = statistics.median(a), statistics.median(b)
    res = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "softlab", "--help"], capture_output=True, text=True
    )
    imported = {line.split("|")[-1].strip() for line in res.stderr.splitlines() if "|" in line}
    heavy = sorted(m for m in imported if m.split(".")[0] in HEAVY)
    print(f"softlab --help      median {ma * 1000:7.1f} ms  (min {min(a) * 1000:.1f}, max {max(a) * 1000:.1f})")
    print(f"python -c 'import typer' median {mb * 1000:7.1f} ms  (min {min(b) * 1000:.1f}, max {max(b) * 1000:.1f})")
    print(f"ratio softlab/typer: {ma / mb:.2f}x;  goal softlab --help < 300 ms: {'met' if ma < 0.3 else 'NOT met'}")
    print(f"heavy modules imported on the --help path: {heavy or 'none'}")
    return 0 if not heavy else 1


if __name__ == "__main__":
    sys.exit(main())

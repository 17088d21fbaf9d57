"""`softlab hand manipulability` (one FingerPen posture) against `softlab --version` and the previous path.

The command's time was the FingerPen posture search (``posture.solve_fingerpen``):
scipy's least squares estimated the Jacobian by calling the hand's kinematics
once per perturbed posture, 13 single-posture calls per Jacobian. The search
now evaluates the 12 perturbed postures in one batched call (the same steps,
the same solution). Three commands, each a fresh process, interleaved:

- ``softlab --version``: the CLI's start-up alone, the floor;
- ``softlab hand manipulability``: the command as shipped (batched Jacobian);
- the same command with the search's previous Jacobian (``jac="2-point"``).

Prints the median of each, the command's time over the start-up floor and the
speed-up over the previous path, then the posture search alone in this process
(best of three of each path), and checks both paths print the same text.

    python benchmarks/bench_ch5_hand_cli.py [--runs 5]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

PREVIOUS = (
    "import functools, sys\n"
    "from softlab_plugins.hands.human_hand import posture\n"
    "posture.solve_fingerpen = functools.partial(posture.solve_fingerpen, jac='2-point')\n"
    "from softlab.cli.app import main\n"
    "main(['hand', 'manipulability'])\n"
)


def timed(cmd: list[str]) -> tuple[float, str]:
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return time.perf_counter() - t0, res.stdout


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    cmds = {
        "softlab --version": [sys.executable, "-m", "softlab", "--version"],
        "softlab hand manipulability": [sys.executable, "-m", "softlab", "hand", "manipulability"],
        "previous (jac=2-point)": [sys.executable, "-c", PREVIOUS],
    }
    outs = {k: timed(c)[1] for k, c in cmds.items()}  # warm the file cache; keep the outputs
    times: dict[str, list[float]] = {k: [] for k in cmds}
    for _ in range(args.runs):  # interleaved, so drift hits every command alike
        for k, c in cmds.items():
            times[k].append(timed(c)[0])
    med = {k: statistics.median(v) for k, v in times.items()}
    for k, v in med.items():
        print(f"{k:<30} median {v:6.3f} s over {args.runs} runs")
    base, new, old = med["softlab --version"], med["softlab hand manipulability"], med["previous (jac=2-point)"]
    print(f"command / --version          {new / base:6.2f}x")
    print(f"previous / --version         {old / base:6.2f}x")
    print(f"speed-up over previous       {old / new:6.2f}x  (beyond start-up: {(old - base) / (new - base):.2f}x)")
    # the search alone, in this process (imports done): best of three of each path, interleaved
    from softlab_plugins.hands.human_hand import posture

    best = {"batched": float("inf"), "2-point": float("inf")}
    for _ in range(3):
        for jac in best:
            t0 = time.perf_counter()
            posture.solve_fingerpen(jac=jac)
            best[jac] = min(best[jac], time.perf_counter() - t0)
    print(f"posture search alone           batched {best['batched']:.3f} s, 2-point {best['2-point']:.3f} s: "
          f"{best['2-point'] / best['batched']:.2f}x")
    same = outs["softlab hand manipulability"] == outs["previous (jac=2-point)"]
    print(f"same output as previous path: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())

"""Sensitivity sweep of the ch. 4 simulation: one campaign job per value of a parameter the thesis leaves open.

The base protocol is ``protocols/ch4_sensitivity.yaml``; each job overrides one
parameter (dotted keys, softlab.engine.campaign) around the defaults: K_f,
K_m,SP, K_m,EP, k_mb, the world's friction, the controller's friction estimate,
the force bounds and the plate size (world and controller together). The table
reports, per job and controller, the mean completion time, mean |f|, the
largest secondary-axis diff of task i), the final and largest detachment angles
of the pick-and-place motion, and the faults.

    python -m softlab_plugins.methods.cooperative_grasp.transport_sweep --store sweep.sqlite [--workers 2]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

C = "method.options.controller."

#: (label, overrides); the first is the base point
SWEEP: list[tuple[str, dict[str, Any]]] = [
    ("base", {}),
    ("k_f=0.02", {C + "k_f": 0.02}),
    ("k_f=0.1", {C + "k_f": 0.1}),
    ("k_m,SP=0.3", {C + "k_m_sp": 0.3}),
    ("k_m,SP=3", {C + "k_m_sp": 3.0}),
    ("k_m,EP=1", {C + "k_m_ep": 1.0}),
    ("k_m,EP=10", {C + "k_m_ep": 10.0}),
    ("k_mb=0.5x", {C + "k_mb": 0.5 * 0.1 * 0.1**2 / 6}),
    ("k_mb=2x", {C + "k_mb": 2.0 * 0.1 * 0.1**2 / 6}),
    ("world mu=0.7/0.6", {"world.options.patch.mu_static": 0.7, "world.options.patch.mu_kinetic": 0.6}),
    ("ctrl mu'_s=0.5", {C + "mu_s": 0.5}),
    ("f=[2,15] N", {C + "f_min": 2.0, C + "f_max": 15.0}),
    ("f=[8,40] N", {C + "f_min": 8.0, C + "f_max": 40.0}),
    ("plate 8 cm", {C + "patch": [0.08, 0.08], "world.options.patch.size": [0.08, 0.08]}),
    ("plate 15 cm", {C + "patch": [0.15, 0.15], "world.options.patch.size": [0.15, 0.15]}),
]


def base_protocol() -> Path:
    here = Path(__file__).resolve()
    for parent in here.parents:
        cand = parent / "protocols" / "ch4_sensitivity.yaml"
        if cand.exists():
            return cand
    raise FileNotFoundError("protocols/ch4_sensitivity.yaml")


def jobs(protocol: str | Path | None = None, seed: int = 0, sweep=SWEEP) -> list:
    from softlab.engine.campaign import CampaignJob

    path = Path(protocol) if protocol else base_protocol()
    return [CampaignJob(protocol=path, seed=seed, overrides=dict(ov), label=label) for label, ov in sweep]


def table(store: str | Path, run_ids: list[str], labels: list[str]) -> list[dict]:
    """One row per job and controller (from the store's trials)."""
    from softlab.store.read import read_store

    reader = read_store(store)
    rows = []
    for label, rid in zip(labels, run_ids):
        df = reader.trials(rid)
        df = df[df["final"].astype(bool)]
        for ctrl in ("sp", "ep"):
            g = df[df["level.controller"] == ctrl]
            x = g[g["level.task"] == "x"]
            pp = g[g["level.task"] == "pick_and_place"]

            def val(frame, col, fn=lambda s: float(s.mean())):
                col = f"m.{col}"
                return fn(frame[col].dropna()) if col in frame.columns and frame[col].notna().any() else math.nan

            rows.append({
                "job": label, "controller": ctrl,
                "t_x": val(x, "completion_time"), "t_pp": val(pp, "completion_time"),
                "f": val(g, "mean_force"),
                "diff_sec_x": max(val(x, "diff_y"), val(x, "diff_z")),
                "detach_pp_deg": max(val(pp, "detach_x_deg"), val(pp, "detach_y_deg")),
                "detach_max_pp_deg": max(val(pp, "detach_x_max_deg"), val(pp, "detach_y_max_deg")),
                "outcomes": ",".join(str(o) for o in g["outcome"].tolist()),
            })
    return rows


def format_table(rows: list[dict]) -> str:
    def f(v, nd=2):
        return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{nd}f}"

    lines = ["| job | ctrl | t x (s) | t p&p (s) | mean |f| (N) | secondary diff x-task (m) | "
             "p&p detach final / max (deg) | outcomes |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['job']} | {r['controller'].upper()} | {f(r['t_x'], 1)} | {f(r['t_pp'], 1)} | {f(r['f'])} | "
                     f"{f(r['diff_sec_x'], 3)} | {f(r['detach_pp_deg'])} / {f(r['detach_max_pp_deg'])} | "
                     f"{r['outcomes']} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from softlab.engine.campaign import run_campaign

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--store", required=True, help="SQLite store for the sweep's runs")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--executor", default="process")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    js = jobs(seed=args.seed)

    def progress(done, total, job, outcome):
        print(f"[{done}/{total}] {job.label}: {outcome}", flush=True)

    ids = run_campaign(js, executor=args.executor, max_workers=args.workers, progress=progress, store=args.store)
    print(format_table(table(args.store, ids, [j.label for j in js])))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The ch. 4 tables from a run's trials: Fig. 4.7 (characterization), Table 4.1, §4.4.2's comparisons, Table 4.2, SPARC.

Input is the store's trials DataFrame (``level.<var>``, ``m.<metric>``,
``status``, ``final`` ... columns); only final, done attempts count. Pure
functions returning plain dicts/lists, ready for ``softlab show``.

Reading the SPARC ratios: SPARC is negative and closer to zero is smoother,
so with both indices negative the ratio EP/SP = SPARC_EP / SPARC_SP is below 1
when EP's index is closer to zero, i.e. **a ratio < 1 means EP smoother**.
The thesis reads its ratios 1.23, 1.07, 2.08 (three fastest subjects) as EP
being smoother; by the definition above those ratios say the opposite (EP's
SPARC further from zero), unless the thesis divided SP by EP. softlab reports
EP/SP and says which method each ratio favours.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

AXES = ("x", "y", "z")
SPARC_READING = "SPARC < 0, closer to 0 is smoother: EP/SP < 1 means EP smoother"


def _opts(protocol: Any) -> dict:
    method = getattr(protocol, "method", None)
    return dict(getattr(method, "options", None) or {})


def _final(trials: Any) -> Any:
    df = trials
    if "final" in df.columns:
        df = df[df["final"].astype(bool)]
    if "status" in df.columns:
        df = df[df["status"] == "done"]
    return df


def _col(df: Any, name: str) -> str | None:
    for c in (f"level.{name}", name):
        if c in df.columns:
            return c
    return None


def _mean_std(x) -> dict:
    a = np.asarray([v for v in x if v is not None and np.isfinite(v)], float)
    if a.size == 0:
        return {"mean": None, "std": None, "n": 0}
    return {"mean": float(a.mean()), "std": float(a.std(ddof=1)) if a.size > 1 else 0.0, "n": int(a.size)}


def characterization_table(trials: Any, controller_var: str = "controller", task_var: str = "task",
                           main_axis: dict[str, str] | None = None) -> list[dict]:
    """Fig. 4.7's table: per task and controller, t, |f|, |m|, |v|, |ω| (mean, sd over trials), diff, maxstd.

    diff: |final − initial| position per axis averaged over the trials;
    maxstd: the largest per-trial standard deviation of each secondary axis
    (None on the task's main axis), as the thesis defines them.
    """
    df = _final(trials)
    cc, tc = _col(df, controller_var), _col(df, task_var)
    if cc is None or df.empty:
        return []
    main_axis = main_axis or {"x": "x", "y": "y", "z": "z"}
    rows = []
    groups = df.groupby([tc, cc], sort=True) if tc else df.groupby([cc], sort=True)
    for key, g in groups:
        task, ctrl = (key if tc else (None, key[0] if isinstance(key, tuple) else key))
        row: dict[str, Any] = {"task": task, "controller": ctrl, "n": int(len(g))}
        for name, m in (("t", "completion_time"), ("f", "mean_force"), ("m", "mean_torque"),
                        ("v", "mean_speed"), ("w", "mean_angular_speed")):
            col = f"m.{m}"
            row[name] = _mean_std(g[col]) if col in g.columns else {"mean": None, "std": None, "n": 0}
        main = main_axis.get(str(task))
        row["diff"] = [float(np.nanmean(g[f"m.diff_{a}"])) if f"m.diff_{a}" in g.columns else None for a in AXES]
        row["maxstd"] = [None if a == main else (float(np.nanmax(g[f"m.std_{a}"])) if f"m.std_{a}" in g.columns else None)
                         for a in AXES]
        rows.append(row)
    return rows


def _per_participant(df: Any, cc: str) -> dict[str, list[tuple[int, str, float]]]:
    out: dict[str, list[tuple[int, str, float]]] = {}
    for _, r in df.sort_values("index").iterrows():
        t = r.get("m.completion_time")
        if t is None or not np.isfinite(t):
            continue
        out.setdefault(str(r["participant"]), []).append((int(r["index"]), str(r[cc]).lower(), float(t)))
    return out


def _pairs(df: Any, cc: str, metric: str) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Per participant mean of a metric under SP and under EP (participants with both)."""
    col = f"m.{metric}"
    if col not in df.columns:
        return [], np.zeros(0), np.zeros(0)
    ids, sp, ep = [], [], []
    for pid, g in df.groupby("participant", sort=True):
        a = g[g[cc].astype(str).str.lower() == "sp"][col].dropna()
        b = g[g[cc].astype(str).str.lower() == "ep"][col].dropna()
        if len(a) and len(b):
            ids.append(str(pid))
            sp.append(float(a.mean()))
            ep.append(float(b.mean()))
    return ids, np.asarray(sp), np.asarray(ep)


def _compare(sp: np.ndarray, ep: np.ndarray) -> dict:
    from softlab.analysis.stats import paired_comparison

    if sp.size < 3:
        return {"n": int(sp.size)}
    res = paired_comparison(sp, ep)
    return {"test": res.test, "reason": res.reason, "p": res.p, "statistic": res.statistic, "d_z": res.d,
            "n": res.n, "mean_sp": res.mean_a, "mean_ep": res.mean_b, "mean_ep_minus_sp": res.mean_diff}


def pick_and_place_tables(trials: Any, controller_var: str = "controller", test_phase: str = "test",
                          training_phase: str = "training") -> dict:
    """Table 4.1, the paired comparisons of §4.4.2.1, Table 4.2, precision, detachment and SPARC (§4.4.2)."""
    df = _final(trials)
    cc = _col(df, controller_var)
    if cc is None or df.empty:
        return {}
    df = df.copy()
    df[cc] = df[cc].astype(str).str.lower()
    test = df[df["phase"] == test_phase] if "phase" in df.columns else df
    out: dict[str, Any] = {}
    # Table 4.1: test-phase means
    t41 = {}
    for ctrl in ("sp", "ep"):
        g = test[test[cc] == ctrl]
        t41[ctrl] = {k: (float(g[f"m.{m}"].mean()) if f"m.{m}" in g.columns and len(g) else None)
                     for k, m in (("t", "completion_time"), ("v", "mean_speed"), ("f", "mean_force"))}
    out["table_4_1"] = t41
    # paired comparisons on completion time
    per = _per_participant(df, cc)
    first_two = {}
    began_ep = []
    for pid, rows in per.items():
        rows = sorted(rows)
        first = rows[:2]
        kinds = {k for _, k, _ in first}
        if kinds == {"sp", "ep"}:
            d = {k: t for _, k, t in first}
            first_two[pid] = d["sp"] - d["ep"]
            if first[0][1] == "ep":
                began_ep.append(d["sp"] - d["ep"])
    ids, sp, ep = _pairs(test, cc, "completion_time")
    diffs = sp - ep
    out["comparisons"] = {
        "first_two_trials": {
            "faster_with_ep": int(sum(1 for v in first_two.values() if v > 0)), "participants": len(first_two),
            "mean_sp_minus_ep_s": float(np.mean(list(first_two.values()))) if first_two else None,
        },
        "began_with_ep": {"participants": len(began_ep),
                          "mean_sp_minus_ep_s": float(np.mean(began_ep)) if began_ep else None},
        "test_phase": {"faster_with_ep": int(np.sum(diffs > 0)), "participants": len(ids),
                       "mean_sp_minus_ep_s": float(np.mean(diffs)) if len(ids) else None,
                       "paired_test": _compare(sp, ep)},
    }
    # Table 4.2: the three fastest in the test phase, their 1st, 2nd (training) and 3rd (test) trial per controller
    fastest = []
    if len(ids):
        mean_test = {pid: (s + e) / 2 for pid, s, e in zip(ids, sp, ep)}
        fastest = sorted(mean_test, key=mean_test.get)[:3]
    t42 = {}
    for pid in fastest:
        rows = sorted(per.get(pid, []))
        t42[pid] = {ctrl: [t for _, k, t in rows if k == ctrl] for ctrl in ("sp", "ep")}
    out["table_4_2"] = t42
    # precision and contact permanence (test phase)
    prec = {}
    for ctrl in ("sp", "ep"):
        g = test[test[cc] == ctrl]
        prec[ctrl] = {k: (float(g[f"m.{m}"].mean()) if f"m.{m}" in g.columns and len(g) else None)
                      for k, m in (("placement_error_m", "placement_error"), ("placement_angle_deg", "placement_angle_deg"),
                                   ("detach_x_deg", "detach_x_deg"), ("detach_y_deg", "detach_y_deg"),
                                   ("detach_x_max_deg", "detach_x_max_deg"), ("detach_y_max_deg", "detach_y_max_deg"))}
    out["precision_and_contact"] = prec
    out["sparc"] = {"all": sparc_ratios(df, cc), "three_fastest": sparc_ratios(df[df["participant"].isin(fastest)], cc)}
    return out


def sparc_ratios(df: Any, cc: str) -> dict:
    """Mean SPARC per axis and controller, the EP/SP ratio and which controller it favours."""
    out = {}
    for a in AXES:
        col = f"m.sparc_{a}"
        if col not in df.columns:
            continue
        sp = df[df[cc] == "sp"][col].dropna()
        ep = df[df[cc] == "ep"][col].dropna()
        if not len(sp) or not len(ep):
            continue
        msp, mep = float(sp.mean()), float(ep.mean())
        ratio = mep / msp if msp != 0 else math.nan
        out[a] = {"sp": msp, "ep": mep, "ep_over_sp": ratio,
                  "smoother": "ep" if ratio < 1 else ("sp" if ratio > 1 else "equal")}
    return out


def summarize(trials: Any, protocol: Any, options: Any = None) -> dict:
    """The method's tables for ``softlab show``: characterization or pick-and-place, by the protocol's phases."""
    o = _opts(protocol)
    cv = o.get("controller_variable", "controller")
    tv = o.get("task_variable", "task")
    phases = [p.name for p in getattr(protocol, "phases", [])]
    out: dict[str, Any] = {}
    if "test" in phases:
        pp = pick_and_place_tables(trials, cv)
        if any((pp.get("sparc") or {}).values()):  # the reading goes with a SPARC table, never without one
            out["reading"] = SPARC_READING
        out["pick_and_place"] = pp
    else:
        out["characterization"] = characterization_table(trials, cv, tv)
    return out


def format_characterization(rows: list[dict]) -> str:
    """Fig. 4.7's table as text (the docs print this)."""
    def ms(d, nd=3):
        return "-" if d["mean"] is None else f"{d['mean']:.{nd}f} (±{d['std']:.{nd}f})"

    def vec(v):
        return "[" + ", ".join("-" if x is None else f"{x:.3f}" for x in v) + "]"

    lines = ["| task | ctrl | t (s) | f (N) | m (N·m) | v (m/s) | ω (rad/s) | diff (m) | maxstd (m) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['task']} | {str(r['controller']).upper()} | {ms(r['t'], 2)} | {ms(r['f'], 2)} | "
                     f"{ms(r['m'], 3)} | {ms(r['v'], 3)} | {ms(r['w'], 4)} | {vec(r['diff'])} | {vec(r['maxstd'])} |")
    return "\n".join(lines)

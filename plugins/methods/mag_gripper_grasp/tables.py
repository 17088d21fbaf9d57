"""``softlab show``'s tables for the ch. 3 protocols: the simulation's results beside the thesis's (§3.3).

One table per run, named after the thesis's: Table 3.1 (plate size), Table 3.2
(garments), §3.3.3 (with and without the electromagnet), §3.3.4 (target
error), §3.3.5 (small objects). Rows are the levels of the protocol's
variables; the thesis's columns (facts.md, thesis ch. 3) stand next to the
simulated ones, which are untuned. The measures are ``measures.py``'s.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .measures import mark_spread

FACE_RADIUS = 0.010  # m, the magnet's face (the world's FACE_RADIUS): its print on the plate

# the thesis's numbers by variable and level (ch. 3, Tables 3.1-3.2 and §3.3.3-3.3.5)
THESIS: dict[str, tuple[str, dict[Any, dict[str, Any]]]] = {
    "plate_side_mm": ("Table 3.1: plate size (T-shirt)", {
        10: {"thesis successes": "8/10", "thesis mark radius (mm)": 15.1},
        18: {"thesis successes": "9/10", "thesis mark radius (mm)": 21.2},
        25: {"thesis successes": "9/10", "thesis mark radius (mm)": 24.5}}),
    "garment": ("Table 3.2: garments (1.8 cm plate)", {
        "tshirt": {"weight, thickness": "125 g, 0.4 mm", "thesis successes": "5/5", "thesis distance (mm)": 6},
        "pullover": {"weight, thickness": "266 g, 0.7 mm", "thesis successes": "5/5", "thesis distance (mm)": 5},
        "bib": {"weight, thickness": "43 g, 1.3 mm", "thesis successes": "5/5", "thesis distance (mm)": 3},
        "towel": {"weight, thickness": "148 g, 2.5 mm", "thesis successes": "4/5", "thesis distance (mm)": 2}}),
    "magnet": ("§3.3.3: with and without the electromagnet (T-shirt, 1.8 cm plate)", {
        "on": {"thesis jaw-mark distance (cm)": "~5"}, "off": {"thesis jaw-mark distance (cm)": "~10"}}),
    "object": ("§3.3.5: common small objects", {
        k: {"thesis": "12/12 over all objects"} for k in ("box", "comb", "barrette", "paper_clip")}),
    "error_x_mm": ("§3.3.4: target error 1 cm (T-shirt, 1.8 cm plate)", {}),
}
UNCERTAINTY_NOTE = {"thesis": "7/10 attracted, 3 of them not sensed"}


def _thesis_row(name: str, level: Any) -> dict[str, Any]:
    rows = THESIS[name][1]
    for key, row in rows.items():
        if key == level or (isinstance(key, (int, float)) and _number(level) == key):
            return row
    return {}


def _number(x: Any) -> float | None:
    try:
        return float(x)
    except (TypeError, ValueError):
        return None


def _mean(t, col: str, digits: int = 1) -> float | None:
    if col not in t or not t[col].notna().any():
        return None
    return round(float(t[col].dropna().mean()), digits)


def summarize(trials: Any, protocol: Any) -> dict:
    """{title: rows}: per level (cell) the successes, contacts and the measures, beside the thesis's."""
    if trials is None or len(trials) == 0:
        return {}
    levels = [c for c in trials.columns if c.startswith("level.")]
    names = [c[len("level."):] for c in levels]
    key = next((n for n in THESIS if n in names), None)
    title = THESIS[key][0] if key else "grasps (simulation)"
    world = dict(getattr(getattr(protocol, "world", None), "options", None) or {})
    rows = []
    groups = trials.groupby(levels, sort=False) if levels else [((), trials)]
    for values, t in groups:
        values = values if isinstance(values, tuple) else (values,)
        row: dict[str, Any] = dict(zip(names, values))
        if key == "error_x_mm":
            row.update(UNCERTAINTY_NOTE)
        elif key:
            row.update(_thesis_row(key, row[key]))
        ok = t["success"].dropna() if "success" in t else []
        row["successes"] = f"{int(sum(bool(x) for x in ok))}/{len(t)}"
        for m, label in (("m.contact", "contact sensed"), ("m.blind", "blind grasps")):
            if m in t:
                row[label] = int(t[m].fillna(0).sum())
        if {"m.contact", "m.blind"} <= set(t.columns):
            first = (t["m.contact"].fillna(0) == 1) & (t["m.blind"].fillna(0) == 0)
            row["sensed on the first descent"] = int(first.sum())  # what the thesis's trials had: no blind grasp
            if "success" in t:
                row["successes without the blind grasp"] = f"{int((first & t['success'].fillna(False).astype(bool)).sum())}/{len(t)}"
        for m, label in (("m.attraction_distance_mm", "attraction distance (mm, mean)"),
                         ("m.jaw_mark_distance_mm", "jaw-mark distance (mm, mean)"),
                         ("m.fabric_caught_cm2", "fabric caught (cm², mean)"),
                         ("m.wrinkle_deg", "wrinkle (deg, mean)")):
            v = _mean(t, m)
            if v is not None:
                row[label] = v
        side = _number(row.get("plate_side_mm", world.get("plate_side_mm", 18.0)))
        if world.get("object", "garment") == "garment" and "object" not in row and side \
                and {"m.mark_x_mm", "m.mark_y_mm"} <= set(t.columns):
            touched = t[t["m.contact"] == 1] if "m.contact" in t else t  # a print needs the face on the plate
            c = touched[["m.mark_x_mm", "m.mark_y_mm"]].dropna().to_numpy() * 1e-3
            if len(c):
                row["mark spread (mm)"] = round(mark_spread(c, FACE_RADIUS, side * 1e-3) * 1e3, 1)
        if "m.grasp_offset_mm" in t and t["m.grasp_offset_mm"].notna().any():
            row["grasp offset (mm, max)"] = round(float(np.nanmax(t["m.grasp_offset_mm"])), 1)
        rows.append(row)
    return {title + " (simulation, untuned)": rows}

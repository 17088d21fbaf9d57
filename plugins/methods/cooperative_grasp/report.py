"""The ch. 4 sections of ``softlab report``: Fig. 4.7's table and Figs. 4.5/4.6's trajectories, or Table 4.1 onwards.

The tables are :mod:`.tables`' (the ones ``softlab show`` prints, read from
the run's show document, so report and show agree); the trajectories are
the plate's recorded ``plate`` stream (x, y, z against time, one panel per
axis, one line per trial) of each task and controller, as Figs. 4.5
(Single Point) and 4.6 (Extended Patch) show task ii). matplotlib is
imported inside the figure function only.
"""

from __future__ import annotations

from typing import Any

CONTROLLER_NAMES = {"sp": "Single Point", "ep": "Extended Patch"}
_FIG = {"sp": "4.5", "ep": "4.6"}
MAX_LINES = 10


def _ms(d: Any) -> tuple:
    d = d or {}
    return d.get("mean"), d.get("std")


def characterization_rows(rows: list[dict]) -> tuple[list[str], list[list]]:
    """Fig. 4.7's table as flat columns: mean and sd of t, |f|, |m|, |v|, |ω|; diff and maxstd per axis."""
    cols = ["task", "controller", "n"]
    for k, unit in (("t", "s"), ("f", "N"), ("m", "N·m"), ("v", "m/s"), ("w", "rad/s")):
        name = "ω" if k == "w" else k
        cols += [f"{name} mean ({unit})", f"{name} sd"]
    cols += [f"diff {a} (m)" for a in "xyz"] + [f"maxstd {a} (m)" for a in "xyz"]
    out = []
    for r in rows:
        row = [r["task"], str(r["controller"]).upper(), r["n"]]
        for k in ("t", "f", "m", "v", "w"):
            row += list(_ms(r.get(k)))
        row += list(r.get("diff") or [None] * 3) + list(r.get("maxstd") or [None] * 3)
        out.append(row)
    return cols, out


def trajectory_figure(samples: list[tuple[int, Any]], task: str, controller: str) -> Any:
    """One panel per axis: the plate's position (mm, from its start) against time, one line per trial."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 6.0))
    axes = fig.subplots(3, 1, sharex=True)
    for index, df in samples:
        t = df["t"].to_numpy() - float(df["t"].iloc[0])
        for ax, a in zip(axes, "xyz"):
            v = df[a].to_numpy()
            ax.plot(t, (v - v[0]) * 1e3, lw=1.2, label=f"trial {index}")
    for ax, a in zip(axes, "xyz"):
        ax.set_ylabel(f"{a} (mm)")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    axes[0].legend(loc="best", fontsize=7, ncol=min(5, max(1, len(samples))))
    name = CONTROLLER_NAMES.get(controller, controller)
    fig.suptitle(f"{name}, task {task}: plate position per axis" +
                 (f" (as Fig. {_FIG[controller]})" if controller in _FIG else ""))
    fig.tight_layout()
    return fig


def _trajectory_figures(run: Any) -> list:
    from softlab.report import Figure

    if "plate" not in run.streams():
        return []
    o = run.method_options
    cv, tv = o.get("controller_variable", "controller"), o.get("task_variable", "task")
    df = run.final_trials()
    cc = f"level.{cv}" if f"level.{cv}" in df else None
    tc = f"level.{tv}" if f"level.{tv}" in df else None
    if cc is None or df.empty:
        return []
    plate = run.stream("plate")
    figures = []
    keys = [tc, cc] if tc else [cc]
    for key, g in df.groupby(keys, sort=True):
        key = key if isinstance(key, tuple) else (key,)
        task, ctrl = (str(key[0]), str(key[1]).lower()) if tc else (str(o.get("task", "")), str(key[0]).lower())
        samples = []
        for _, r in g.sort_values("index").iterrows():
            s = plate[(plate["index"] == r["index"]) & (plate["attempt"] == r["attempt"])]
            if len(s) > 1:
                samples.append((int(r["index"]), s))
        if not samples:
            continue
        name = CONTROLLER_NAMES.get(ctrl, ctrl)
        shown = samples[:MAX_LINES]  # a readable figure: the thesis draws 5 trials
        more = f" (the first {len(shown)} of {len(samples)})" if len(shown) < len(samples) else ""
        figures.append(Figure(
            alt=f"Plate position x, y and z in mm against time in seconds for {len(shown)} trial(s) of task {task} "
                f"with the {name} controller",
            figure=trajectory_figure(shown, task, ctrl),
            caption=f"{name} ({ctrl.upper()}), task {task}: {len(shown)} trial(s){more}, position relative to the "
                    "start."))
    return figures


def _records_table(title: str, rows: list[dict], note: str = "") -> Any:
    from softlab.report import Table

    return Table.from_records(rows, title, note)


def pick_and_place_tables(pp: dict) -> list:
    """Table 4.1, §4.4.2.1's comparisons, Table 4.2, precision and contact, SPARC ratios, as report tables."""
    from softlab.report import Table

    out = []
    t41 = pp.get("table_4_1") or {}
    if t41:
        out.append(Table(["controller", "t (s)", "|v| (m/s)", "|f| (N)"],
                         [[c.upper(), v.get("t"), v.get("v"), v.get("f")] for c, v in t41.items()],
                         "Table 4.1: test-phase means"))
    comp = pp.get("comparisons") or {}
    if comp:
        rows = []
        for k, v in comp.items():
            test = v.get("paired_test") or {}
            rows.append([k.replace("_", " "), v.get("faster_with_ep"), v.get("participants"),
                         v.get("mean_sp_minus_ep_s"), test.get("test"), test.get("p"), test.get("d_z")])
        out.append(Table(["comparison", "faster with EP", "participants", "mean SP − EP (s)", "test", "p", "d_z"],
                         rows, "Completion time, SP against EP (§4.4.2.1)"))
    t42 = pp.get("table_4_2") or {}
    if t42:
        out.append(Table(["participant", "SP trials (s)", "EP trials (s)"],
                         [[pid, v.get("sp"), v.get("ep")] for pid, v in t42.items()],
                         "Table 4.2: the three fastest participants, completion time per trial"))
    prec = pp.get("precision_and_contact") or {}
    if prec:
        names = list(dict.fromkeys(k for v in prec.values() for k in v))
        out.append(Table(["controller", *names], [[c.upper(), *[v.get(n) for n in names]] for c, v in prec.items()],
                         "Precision and contact permanence (test phase)"))
    for which, ratios in (pp.get("sparc") or {}).items():
        if ratios:
            out.append(Table(["axis", "SPARC SP", "SPARC EP", "EP/SP", "smoother"],
                             [[a, v["sp"], v["ep"], v["ep_over_sp"], v["smoother"]] for a, v in ratios.items()],
                             f"SPARC ({which.replace('_', ' ')})"))
    return out


def sections(run: Any) -> list:
    """The ch. 4 sections of a run of ``cooperative_transport``."""
    from softlab.report import Section, Table

    method = run.show.get("method") or {}
    out = []
    if "characterization" in method:
        cols, rows = characterization_rows(method["characterization"])
        out.append(Section(
            "Characterization (Fig. 4.7)",
            "Per task and controller: completion time t and the mean norms of force f, torque m, linear velocity v "
            "and angular velocity ω (mean and sd over trials); diff: |final − initial| position per axis; maxstd: "
            "the largest per-trial sd of each secondary axis (none on the task's main axis).",
            [Table(cols, rows)], _trajectory_figures(run)))
    if "pick_and_place" in method:
        text = "Pick-and-place experiments (§4.4.2): test-phase means, paired comparisons of completion time."
        if method.get("reading"):
            text += "\n" + method["reading"]
        out.append(Section("Pick and place (Tables 4.1, 4.2)", text, pick_and_place_tables(method["pick_and_place"]),
                           _trajectory_figures(run)))
    return out

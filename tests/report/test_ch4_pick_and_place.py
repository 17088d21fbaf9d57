"""The ch. 4 pick-and-place section's tables (Tables 4.1, 4.2, the comparisons, SPARC) hold the numbers of the
method's summary, the one `softlab show --json` prints (a full run takes a minute: synthetic trials here)."""

import json
from types import SimpleNamespace

import numpy as np
import pandas as pd

from softlab.cli.results import _clean
from softlab_plugins.methods.cooperative_grasp.report import pick_and_place_tables
from softlab_plugins.methods.cooperative_grasp.tables import summarize


def _trials(seed=7):
    rng = np.random.default_rng(seed)
    rows = []
    for p in ("P1", "P2", "P3", "P4"):
        for j, c in enumerate(["sp", "ep", "sp", "ep", "sp", "ep"]):
            rows.append({"index": len(rows), "participant": p, "phase": "training" if j < 4 else "test",
                         "level.controller": c, "m.completion_time": float(rng.uniform(20, 40)),
                         "m.mean_speed": float(rng.uniform(0.01, 0.03)), "m.mean_force": float(rng.uniform(5, 9)),
                         "m.sparc_x": float(rng.uniform(-5, -1)), "m.placement_error": float(rng.uniform(0, 0.02))})
    df = pd.DataFrame(rows)
    df["final"] = True
    df["status"] = "done"
    return df


def test_pick_and_place_tables_are_the_summary_numbers():
    protocol = SimpleNamespace(method=SimpleNamespace(options={}),
                               phases=[SimpleNamespace(name="training"), SimpleNamespace(name="test")])
    pp = json.loads(json.dumps(_clean(summarize(_trials(), protocol))))["pick_and_place"]  # as show --json has it
    tables = {t.title: t for t in pick_and_place_tables(pp)}
    t41 = tables["Table 4.1: test-phase means"]
    assert t41.rows == [[c.upper(), pp["table_4_1"][c]["t"], pp["table_4_1"][c]["v"], pp["table_4_1"][c]["f"]]
                        for c in ("sp", "ep")]
    test = [r for r in tables["Completion time, SP against EP (§4.4.2.1)"].rows if r[0] == "test phase"][0]
    want = pp["comparisons"]["test_phase"]
    assert test[1:4] == [want["faster_with_ep"], want["participants"], want["mean_sp_minus_ep_s"]]
    assert test[4:] == [want["paired_test"]["test"], want["paired_test"]["p"], want["paired_test"]["d_z"]]
    t42 = tables["Table 4.2: the three fastest participants, completion time per trial"]
    assert [r[0] for r in t42.rows] == list(pp["table_4_2"]) and len(t42.rows) == 3
    sparc = tables["SPARC (all)"]
    x = pp["sparc"]["all"]["x"]
    assert sparc.rows == [["x", x["sp"], x["ep"], x["ep_over_sp"], x["smoother"]]]

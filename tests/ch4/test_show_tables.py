"""The ch. 4 method's tables for `softlab show`: the SPARC reading comes only with a SPARC table."""

from types import SimpleNamespace

import pandas as pd

from softlab.cli.results import render_tables
from softlab_plugins.methods.cooperative_grasp.tables import SPARC_READING, summarize


def _protocol(*phases):
    return SimpleNamespace(method=SimpleNamespace(options={}), phases=[SimpleNamespace(name=p) for p in phases])


def _trials(rows):
    df = pd.DataFrame(rows)
    df["final"] = True
    df["status"] = "done"
    return df


def test_characterization_has_its_table_and_no_sparc_reading():
    rows = [{"index": i, "participant": "P01", "phase": "characterization", "level.controller": c,
             "level.task": "x", "m.completion_time": 20.0 + i, "m.sparc_x": -1.5}
            for i, c in enumerate(["sp", "ep", "sp", "ep"])]
    out = summarize(_trials(rows), _protocol("characterization"))
    assert "reading" not in out
    assert [r["controller"] for r in out["characterization"]] == ["ep", "sp"]
    assert not any("SPARC" in line for line in render_tables(out))


def test_pick_and_place_reading_sits_with_its_sparc_table():
    rows = []
    for p in ("P1", "P2", "P3"):
        for j, c in enumerate(["sp", "ep", "sp", "ep", "sp", "ep"]):
            rows.append({"index": len(rows), "participant": p, "phase": "training" if j < 4 else "test",
                         "level.controller": c, "m.completion_time": 40.0 - j, "m.sparc_x": -2.0 if c == "ep" else -4.0})
    out = summarize(_trials(rows), _protocol("training", "test"))
    assert out["reading"] == SPARC_READING
    assert out["pick_and_place"]["sparc"]["all"]["x"]["smoother"] == "ep"
    # without SPARC metrics there is no SPARC table, so no reading either
    out = summarize(_trials([{k: v for k, v in r.items() if k != "m.sparc_x"} for r in rows]),
                    _protocol("training", "test"))
    assert "reading" not in out

"""Headless progress lines: each finished trial names its condition."""

import io

from softlab.engine.progress import ProgressPrinter


def _spec(index, **levels):
    return {"index": index, "phase": "characterization", "participant": "p01", "levels": levels, "codes": {}}


def test_trial_line_names_the_condition():
    out = io.StringIO()
    p = ProgressPrinter(stream=out)
    p({"type": "run-start", "run": "r1", "protocol_name": "demo", "backend": "sim", "seed": 0,
       "schedule": [_spec(0, controller="sp", task="x"), _spec(1, controller="ep", task="x")]})
    p({"type": "trial-stop", "index": 1, "attempt": 0, "status": "done", "success": True, "outcome": "placed",
       "metrics": {"completion_time": 21.5}, "final": True})
    line = out.getvalue().splitlines()[-1]
    assert line.startswith("[2/2] done     success  controller=ep task=x  attempt 0 placed")
    assert "completion_time=21.5" in line


def test_blinded_variable_shows_its_code_and_trial_start_spec_wins():
    out = io.StringIO()
    p = ProgressPrinter(stream=out)
    p({"type": "run-start", "run": "r1", "protocol_name": "demo", "backend": "sim", "seed": 0, "schedule": []})
    spec = {**_spec(0, controller="ep"), "codes": {"controller": "B"}}
    p({"type": "trial-start", "index": 0, "attempt": 0, "spec": spec})
    p({"type": "trial-stop", "index": 0, "attempt": 0, "status": "failed", "success": None, "outcome": "",
       "metrics": {}, "final": True})
    assert "controller=ep [B]  attempt 0" in out.getvalue().splitlines()[-1]


def test_no_variables_no_condition_words():
    out = io.StringIO()
    p = ProgressPrinter(stream=out)
    p({"type": "run-start", "run": "r1", "protocol_name": "demo", "backend": "sim", "seed": 0,
       "schedule": [_spec(0)]})
    p({"type": "trial-stop", "index": 0, "attempt": 0, "status": "done", "success": False, "outcome": "dropped",
       "metrics": {}, "final": True})
    assert out.getvalue().splitlines()[-1] == "[1/1] done     failure  attempt 0 dropped"

"""The ch. 1 protocols and rigs: they validate, and a run records the CS of every closure."""

from pathlib import Path

import numpy as np
import pytest

from softlab.engine.runner import run_protocol
from softlab.protocol.loader import load_protocol
from softlab.store.read import read_store
from softlab_plugins.methods.closure_signature.model import line_angle
from softlab_plugins.methods.closure_signature.simulate import simulate_closure

ROOT = Path(__file__).resolve().parents[2]
PROTOCOLS = sorted((ROOT / "protocols").glob("ch1_closures_*.yaml"))  # the tabletop ones: tests/ch1_tabletop


@pytest.mark.parametrize("path", PROTOCOLS, ids=lambda p: p.name)
def test_ch1_protocols_validate(path):
    loaded = load_protocol(path)
    assert loaded.protocol.method.plugin == "closure_signature"


def test_rigs_exist_for_the_protocols():
    assert (ROOT / "devices/rigs/ch1_softhand_sim.yaml").exists()
    assert (ROOT / "devices/rigs/ch1_rbo_hand2_sim.yaml").exists()


def test_run_records_the_cs_of_each_closure(tmp_path):
    """A run through the engine gives the same CS as the stand-alone simulation (same model,
    a 100 Hz control loop instead of the 1 kHz script: a small difference is allowed)."""
    store = tmp_path / "s.sqlite"
    run_id = run_protocol(ROOT / "protocols/ch1_closures_rbo_hand2.yaml", store=store)
    reader = read_store(store)
    trials = reader.trials(run_id)
    assert len(trials) == 2 and trials["success"].all()
    for _, row in trials.iterrows():
        closure = row["level.closure"]
        v = np.array([row["m.v_cs_x"], row["m.v_cs_y"], row["m.v_cs_z"]])
        ref = simulate_closure("rbo_hand2", closure).cs
        assert np.degrees(line_angle(v, ref.v_cs)) < 3.0, closure
        assert np.isfinite(row["m.thesis_angle_deg"])
    pts = reader.stream(run_id, "points", index=0)
    assert {"t", "thumb_tip_x", "palm_ulnar_z"} <= set(pts.columns) and len(pts) > 50

"""The design sweep as a campaign on a 2-worker Dask LocalCluster: the same numbers as in this process."""

from pathlib import Path

import pytest

pytest.importorskip("distributed")

from softlab.engine.campaign import CampaignJob, run_campaign  # noqa: E402
from softlab.store.read import read_store  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def test_design_sweep_on_dask_equals_in_process(tmp_path, monkeypatch):
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    base = {"variables.turns.levels": [1200], "variables.grade.levels": ["N52_thesis"],
            "variables.magnet.levels": ["10x5"], "variables.displacement_mm.levels": [20, 27.2],
            "method.options.samples": 16, "method.options.duration_s": 0.4}
    proto = ROOT / "protocols/ch2_design_sweep.yaml"
    jobs = [CampaignJob(proto, seed=11, overrides={**base, "variables.current.levels": [c]}) for c in (0.41, 1.0)]
    ids = run_campaign(jobs, executor="dask", max_workers=2, store=tmp_path / "dask.sqlite")
    local = run_campaign(jobs, executor="inprocess", store=tmp_path / "local.sqlite")
    with read_store(tmp_path / "dask.sqlite") as a, read_store(tmp_path / "local.sqlite") as b:
        assert sorted(x["id"] for x in a.runs()) == sorted(ids)
        for x, y in zip(ids, local):
            ta, tb = a.trials(x), b.trials(y)
            assert len(ta) == 2 and (ta["status"] == "done").all()
            assert ta["m.p_success"].tolist() == tb["m.p_success"].tolist()
            assert a.streams(x) == b.streams(y) == ["design"]

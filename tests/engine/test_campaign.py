"""Campaigns: sweeps with dotted-key overrides through the in-process, thread and process executors."""

import os
from pathlib import Path

import pytest

import fakes_engine
from softlab.engine.campaign import CampaignJob, apply_overrides, run_campaign
from softlab.errors import ProtocolError
from softlab.store.read import read_store

TESTS = Path(__file__).resolve().parents[1]


@pytest.fixture
def pm_exec(pm):
    import softlab_plugins.executors as executors

    pm.add(executors, name="executors")
    return pm


def test_overrides_set_nested_keys_and_list_items():
    text = fakes_engine.protocol_text()
    out = apply_overrides(text, {"participants.count": 3, "method.options.ticks": 4, "phases.0.repetitions": 1})
    import yaml

    d = yaml.safe_load(out)
    assert d["participants"]["count"] == 3 and d["method"]["options"]["ticks"] == 4
    assert d["phases"][0]["repetitions"] == 1
    with pytest.raises(ProtocolError):
        apply_overrides(text, {"phases.7.repetitions": 1})


def test_inprocess_and_thread_campaigns_share_one_store(pm_exec, tmp_path):
    store = tmp_path / "c.sqlite"
    jobs = [CampaignJob(fakes_engine.protocol_text(), seed=s, overrides={"participants.count": 1 + s % 2})
            for s in range(4)]
    seen = []
    ids = run_campaign(jobs, executor="inprocess", store=store, pm=pm_exec,
                       progress=lambda d, n, job, out: seen.append((d, n)))
    assert len(ids) == 4 and seen[-1] == (4, 4)
    ids2 = run_campaign(jobs, executor="thread", max_workers=2, store=store, pm=pm_exec)
    with read_store(store) as r:
        runs = {x["id"]: x for x in r.runs()}
        assert all(runs[i]["status"] == "done" for i in ids + ids2)
        assert [runs[i]["n_trials"] for i in ids] == [4, 8, 4, 8]
        # same seed, same overrides: the same results, whichever executor ran it
        a = r.trials(ids[1])["m.draw"].tolist()
        b = r.trials(ids2[1])["m.draw"].tolist()
    assert a == b


def test_bad_override_fails_before_any_run(pm_exec, tmp_path):
    jobs = [CampaignJob(fakes_engine.protocol_text(), overrides={"participants.count": 0})]
    with pytest.raises(ProtocolError):
        run_campaign(jobs, executor="inprocess", store=tmp_path / "c.sqlite", pm=pm_exec)
    assert not (tmp_path / "c.sqlite").exists()


def test_process_pool_campaign(pm_exec, tmp_path, monkeypatch):
    # spawned workers load plugins from the environment, as a `softlab` subprocess does
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]))
    monkeypatch.setenv("SOFTLAB_PLUGINS", "criteria")
    monkeypatch.setenv("SOFTLAB_EXTRA_PLUGINS", "fakes_engine")
    p = tmp_path / "proto.yaml"
    p.write_text(fakes_engine.protocol_text())
    jobs = [CampaignJob(p, seed=s, store=tmp_path / f"job{s}.sqlite" if s == 0 else None) for s in range(3)]
    ids = run_campaign(jobs, executor="process", max_workers=2, store=tmp_path / "shared.sqlite", pm=pm_exec)
    assert len(ids) == 3
    assert read_store(tmp_path / "job0.sqlite").run(ids[0])["status"] == "done"
    with read_store(tmp_path / "shared.sqlite") as r:
        assert sorted(x["id"] for x in r.runs()) == sorted(ids[1:])

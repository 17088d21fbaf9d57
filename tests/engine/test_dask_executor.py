"""The dask campaign executor on a LocalCluster: workers return documents, the client writes the store.

A worker killed mid-campaign: its run is rescheduled and recorded exactly
once; with no failures allowed, its job is reported failed (KilledWorker) and
nothing of it reaches the store.
"""

import os
import signal
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")

import fakes_engine  # noqa: E402
from softlab.engine.campaign import CampaignError, CampaignJob, run_campaign  # noqa: E402
from softlab.store.read import read_store  # noqa: E402
from softlab_plugins.executors_dask import DaskCluster  # noqa: E402

TESTS = Path(__file__).resolve().parents[1]


class KillOne(DaskCluster):
    """The dask executor, plus a thread that SIGKILLs the first worker seen running a job."""

    name = "dask_kill_one"
    killed: list = []

    @classmethod
    def create(cls, max_workers=None, **options):
        ex = super().create(max_workers, **options)
        threading.Thread(target=cls._kill_first_busy, args=(ex.client,), daemon=True).start()
        return ex

    @classmethod
    def _kill_first_busy(cls, client):
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            busy = [w for w, tasks in client.processing().items() if tasks]
            if busy:
                time.sleep(0.3)  # well inside a job (8 trials of 0.25 s real sleep each)
                pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
                os.kill(pid, signal.SIGKILL)
                cls.killed.append(pid)
                return
            time.sleep(0.05)


@pytest.fixture
def pm_dask(pm, monkeypatch):
    import softlab_plugins.executors as executors
    from softlab.hookspecs import hookimpl

    class Extra:
        @hookimpl
        def register_executors(self, register):
            register(KillOne)

    pm.add(executors, name="executors")
    pm.add(Extra(), name="kill_one")
    # spawned workers load plugins from the environment, as a `softlab` subprocess does
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]))
    monkeypatch.setenv("SOFTLAB_PLUGINS", "criteria")
    monkeypatch.setenv("SOFTLAB_EXTRA_PLUGINS", "fakes_engine")
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    KillOne.killed.clear()
    return pm


def _jobs(path, n=4):
    return [CampaignJob(path, seed=s) for s in range(n)]


def _trials(store, ids):
    with read_store(store) as r:
        runs = {x["id"]: x for x in r.runs()}
        return runs, {i: r.trial_rows(i) for i in ids}


def test_killed_worker_job_is_rerun_and_recorded_once(pm_dask, tmp_path):
    p = tmp_path / "proto.yaml"
    p.write_text(fakes_engine.protocol_text(method_options="{sleep_s: 0.25}"))
    store = tmp_path / "c.sqlite"
    ids = run_campaign(_jobs(p), executor="dask_kill_one", max_workers=2, store=store, pm=pm_dask)
    assert KillOne.killed, "no worker was killed: the test did not test anything"
    runs, trials = _trials(store, ids)
    assert sorted(runs) == sorted(ids) and len(ids) == 4  # no run twice, none missing
    for i in ids:
        assert runs[i]["status"] == "done"
        keys = [(t["index"], t["attempt"]) for t in trials[i]]
        assert len(keys) == len(set(keys)) == runs[i]["n_trials"] == 8  # every trial exactly once
        assert all(t["status"] == "done" for t in trials[i])
    # the same jobs in this process (without the real-time sleep, which only slows them) give the same
    # results: the rerun on another worker is the same run
    q = tmp_path / "fast.yaml"
    q.write_text(fakes_engine.protocol_text())
    local = run_campaign(_jobs(q), executor="inprocess", store=tmp_path / "l.sqlite", pm=pm_dask)
    with read_store(store) as a, read_store(tmp_path / "l.sqlite") as b:
        for x, y in zip(ids, local):
            assert a.trials(x)["m.draw"].tolist() == b.trials(y)["m.draw"].tolist()
            assert a.streams(x) == b.streams(y) and a.streams(x)


def test_killed_worker_without_failures_allowed_is_marked_failed(pm_dask, tmp_path):
    p = tmp_path / "proto.yaml"
    p.write_text(fakes_engine.protocol_text(method_options="{sleep_s: 0.25}"))
    store = tmp_path / "c.sqlite"
    with pytest.raises(CampaignError) as err:
        run_campaign(_jobs(p), executor="dask_kill_one", max_workers=2, store=store, pm=pm_dask,
                     executor_options={"allowed_failures": 0})
    assert KillOne.killed
    e = err.value
    assert e.errors and all("KilledWorker" in msg for msg in e.errors.values())
    done = [r for r in e.run_ids if r is not None]
    assert len(done) + len(e.errors) == 4
    runs, trials = _trials(store, done)
    assert sorted(runs) == sorted(done)  # the failed job left nothing half-recorded
    assert all(len(trials[i]) == 8 for i in done)


def test_unreachable_scheduler_is_one_clear_error(pm_dask, monkeypatch):
    from softlab.errors import SoftlabError

    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "tcp://127.0.0.1:9")
    with pytest.raises(SoftlabError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:9"):
        DaskCluster.create(2, timeout_s=1)
    with pytest.raises(SoftlabError, match="retries"):
        DaskCluster.create(2, retries=-1)

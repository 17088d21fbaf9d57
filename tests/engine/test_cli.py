"""`softlab run/resume/runs/show/export` in-process: exit codes 0 / 1 / 2, run id on stdout, no tracebacks."""

import json

import pytest

import fakes_engine
from softlab.cli.app import main


from cli_run import cli


def test_run_prints_the_run_id_and_progress_then_show_and_export(pm, write_protocol, tmp_path, capsys):
    store = tmp_path / "s.sqlite"
    code, out, err = cli(capsys, "run", write_protocol(), "--store", store, "--headless")
    assert code == 0, err
    run_id = out.strip()
    assert run_id.startswith("fake-run-") and "[8/8] done" in err and f"run {run_id} done" in err
    code, out, _ = cli(capsys, "runs", "--store", store, "--json")
    assert code == 0 and json.loads(out)[0]["id"] == run_id
    code, out, _ = cli(capsys, "show", run_id[:12], "--store", store, "--json")
    s = json.loads(out)
    assert code == 0 and s["counts"]["final"] == 8
    assert {r["cell"] for r in s["success"]} == {"speed=slow", "speed=fast"}
    assert sum(r["judged"] for r in s["success"]) == 8
    assert {m["metric"] for m in s["metrics"]} >= {"duration", "draw"}
    assert "mean_draw" in s["method"]
    code, out, _ = cli(capsys, "show", run_id, "--store", store)
    assert code == 0 and "success (final done trials" in out
    code, out, _ = cli(capsys, "export", run_id, "--store", store, "--format", "csv", "--out", tmp_path / "x")
    assert code == 0 and (tmp_path / "x" / "trials.csv").exists() and (tmp_path / "x" / "stream-pose.csv").exists()


def test_bad_input_exits_2_with_a_located_message(pm, tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(fakes_engine.protocol_text().replace("plugin: fake_method", "plugin: fake_methd"))
    code, out, err = cli(capsys, "run", bad, "--store", tmp_path / "s.sqlite", "--headless")
    assert code == 2 and "fake_method" in err and "bad.yaml" in err and "Traceback" not in err
    code, _, err = cli(capsys, "run", bad, "--backend", "mars", "--headless")
    assert code == 2 and "backend" in err
    code, _, err = cli(capsys, "show", "nope", "--store", tmp_path / "missing.sqlite")
    assert code == 2 and "no store" in err


def test_rig_that_lacks_a_role_is_bad_input(pm, tmp_path, capsys):
    p = tmp_path / "norole.yaml"
    p.write_text(fakes_engine.protocol_text().replace("    ft: {plugin: fake_ft}\n", ""))
    code, _, err = cli(capsys, "run", p, "--store", tmp_path / "s.sqlite", "--headless")
    assert code == 2 and "'ft'" in err and "norole.yaml" in err and "Traceback" not in err


def test_failed_runs_exit_1_and_stopped_runs_resume(pm, write_protocol, tmp_path, capsys):
    store = tmp_path / "s.sqlite"
    code, out, err = cli(capsys, "run", write_protocol(method_options="{fail_trials: [1]}", policy="abort"),
                         "--store", store, "--headless")
    assert code == 1 and "aborted" in err
    # a pause policy with no operator: the headless run stops (resumable) instead of waiting for ever
    code, out, err = cli(capsys, "run", write_protocol(name="p.yaml", method_options="{fail_trials: [1]}",
                                                       policy="pause"), "--store", store, "--headless")
    assert code == 1 and "softlab resume" in err
    run_id = out.strip()
    code, out, err = cli(capsys, "resume", run_id, "--store", store, "--headless")
    assert code == 0, err
    code, out, err = cli(capsys, "resume", run_id, "--store", store, "--headless")
    assert code == 2 and "nothing to resume" in err


def test_cli_and_plugin_modules_import_nothing_heavy():
    """The run/results commands and the built-in criteria/executor plugins stay light at import."""
    import subprocess
    import sys

    code = ("import sys, softlab.cli.run, softlab.cli.results, softlab_plugins.criteria.plugin, "
            "softlab_plugins.executors, softlab.store, softlab.store.read\n"
            "heavy = {'torch', 'pytorch_kinematics', 'mujoco', 'textual', 'matplotlib', 'pandas', 'scipy'}\n"
            "print(sorted(heavy & set(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_sigterm_stops_a_run_cleanly_and_it_resumes(pm, write_protocol, tmp_path):
    """SIGTERM (a lab's process manager, a closing terminal): the attempt is cut off, the run is
    stopped and resumable, exit code 1."""
    import os
    import signal
    import subprocess
    import sys
    from pathlib import Path

    from softlab.store.read import read_store

    tests = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tests), os.environ.get("PYTHONPATH", "")]),
               SOFTLAB_PLUGINS="criteria", SOFTLAB_EXTRA_PLUGINS="fakes_engine")
    store = tmp_path / "s.sqlite"
    proto = write_protocol(method_options="{sleep_s: 0.2, ticks: 5}")
    p = subprocess.Popen([sys.executable, "-m", "softlab", "run", str(proto), "--store", str(store), "--headless"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True)
    run_id = p.stdout.readline().strip()
    while True:  # wait for the first trial to finish, then stop the run in the middle of the next
        line = p.stderr.readline()
        if not line or "] done" in line:
            break
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 1, err
    assert "softlab resume" in err
    with read_store(store) as r:
        assert r.run(run_id)["status"] == "stopped"
        rows = r.trial_rows(run_id)
    # a stop is seen at the method's next checkpoint: the attempt is cut off, or done if none came
    assert 1 <= len(rows) < 8 and {x["status"] for x in rows} <= {"done", "cutoff"}
    assert all(not x["final"] for x in rows if x["status"] == "cutoff")
    code = subprocess.run([sys.executable, "-m", "softlab", "resume", run_id, "--store", str(store), "--headless"],
                          env=env, capture_output=True, text=True, timeout=120).returncode
    assert code == 0
    assert sorted(x["index"] for x in read_store(store).trial_rows(run_id) if x["final"]) == list(range(8))


def test_run_on_a_terminal_hands_the_engine_to_the_monitor(pm, write_protocol, tmp_path, capsys, monkeypatch):
    import softlab.cli.run as run_cli
    import softlab.tui

    seen = []

    def fake_monitor(handle):  # what softlab.tui.launch_live gets: the running engine, in operator mode
        seen.append((handle.run_id, handle.headless))
        handle.wait(30)

    monkeypatch.setattr(run_cli, "_interactive", lambda headless: not headless)
    monkeypatch.setattr(softlab.tui, "launch_live", fake_monitor)
    code, out, err = cli(capsys, "run", write_protocol(), "--store", tmp_path / "s.sqlite")
    assert code == 0 and seen == [(out.strip(), False)]

    def broken_monitor(handle):
        raise RuntimeError("no terminal")

    monkeypatch.setattr(softlab.tui, "launch_live", broken_monitor)
    code, out, err = cli(capsys, "run", write_protocol(method_options="{sleep_s: 0.05}"), "--store",
                         tmp_path / "s.sqlite")
    assert code == 1 and "the monitor failed" in err and "softlab resume" in err


@pytest.mark.parametrize("seed", ["-1", "12345678901234567890", str(2**63)])
def test_run_and_plan_refuse_a_seed_out_of_range_with_one_line(pm, write_protocol, tmp_path, capsys, seed):
    store = tmp_path / "s.sqlite"
    for command in (["run", write_protocol(), "--store", store, "--headless", "--seed", seed],
                    ["plan", write_protocol(), "--seed", seed]):
        code, out, err = cli(capsys, *command)
        assert code == 2, (command, err)
        assert "Traceback" not in err and "--seed" in err and "out of range" in err and "2**63" in err
        assert len(err.strip().splitlines()) == 1, err
    assert not store.exists() or not json.loads(cli(capsys, "runs", "--store", store, "--json")[1] or "[]")


def test_the_largest_seed_runs(pm, write_protocol, tmp_path, capsys):
    code, out, err = cli(capsys, "run", write_protocol(), "--store", tmp_path / "s.sqlite", "--headless",
                         "--seed", str(2**63 - 1))
    assert code == 0, err
    code, out, _ = cli(capsys, "runs", "--store", tmp_path / "s.sqlite", "--json")
    assert json.loads(out)[0]["seed"] == 2**63 - 1


@pytest.mark.parametrize("seed", [-1, 2**64, True, "7", 7.0])
def test_start_run_and_campaign_jobs_check_the_seed_where_it_enters(pm, write_protocol, tmp_path, seed):
    from softlab.engine.campaign import CampaignJob, run_campaign
    from softlab.engine.runner import start_run
    from softlab.errors import ProtocolError
    from softlab.protocol.loader import load_protocol

    path = write_protocol()
    with pytest.raises(ProtocolError, match="seed"):
        start_run(load_protocol(path, pm=pm), store=tmp_path / "s.sqlite", seed=seed, pm=pm)
    with pytest.raises(ProtocolError, match="seed"):
        run_campaign([CampaignJob(protocol=path, seed=1), CampaignJob(protocol=path, seed=seed)],
                     executor="inprocess", store=tmp_path / "c.sqlite", pm=pm)
    assert not (tmp_path / "c.sqlite").exists()  # no job ran: every seed is checked before the first starts


@pytest.mark.parametrize("args", [["--seed", "-1"], ["--seed", str(2**63 - 2), "--seeds", "5"]])
def test_power_refuses_seeds_out_of_range_before_any_run(pm, write_protocol, tmp_path, capsys, args):
    code, out, err = cli(capsys, "power", write_protocol(), "--metric", "draw", "--within", "speed",
                         "--participants", "2", "--store-dir", tmp_path / "runs", *args)
    assert code == 2 and "out of range" in err and "Traceback" not in err, err
    assert not list((tmp_path / "runs").glob("*.sqlite"))


def test_a_done_run_ends_with_where_its_results_are_and_what_to_run_next(pm, write_protocol, tmp_path, capsys):
    store = tmp_path / "s.sqlite"
    code, out, err = cli(capsys, "run", write_protocol(), "--store", store, "--headless")
    assert code == 0, err
    run_id = out.strip()
    assert out == run_id + "\n"  # stdout is the run id alone: RUN=$(softlab run ... --headless) in scripts
    last = err.strip().splitlines()[-1]
    assert last == (f"done: 8 trials recorded in {store} (run {run_id}) — next: softlab show {run_id} "
                    f"--store {store}")
    code, out, _ = cli(capsys, *last.split("next: softlab ", 1)[1].split())  # the command it names works
    assert code == 0 and run_id in out


def test_a_headless_run_paused_by_a_fault_says_why_it_stopped(pm, write_protocol, tmp_path, capsys):
    store = tmp_path / "s.sqlite"
    code, out, err = cli(capsys, "run", write_protocol(method_options="{fail_trials: [1]}", policy="pause"),
                         "--store", store, "--headless")
    assert code == 1
    run_id = out.strip()
    why = "stopped because it paused (fault) with no operator to resume it (headless)"
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"stopped ({why}): 1 of 8 trials recorded in {store} (run {run_id})"), last
    assert last.endswith(f"continue with: softlab resume {run_id} --store {store}")
    code, out, _ = cli(capsys, "show", run_id, "--store", store)
    assert f"stopped ({why})" in out.splitlines()[0]

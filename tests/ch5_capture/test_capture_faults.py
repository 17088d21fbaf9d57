"""A lost page, as the fault policy says: away longer than reconnect_s during a trial is a device fault
(`retry` shows the trial again, `skip` keeps it failed); a short loss resumes the trial with nothing lost,
in headless Chromium too (the connection cut under a moving finger)."""

import time
from functools import partial
from pathlib import Path

import numpy as np
import pytest
import yaml

from softlab.engine.runner import start_run
from softlab.hardware.clock import WallClock
from softlab.protocol.loader import load_protocol
from softlab.store.read import read_store
from softlab_plugins.methods.fingerpen.figures import figure
from softlab_plugins.sensors.touchscreen.browser import canvas_geometry, to_client

from tests.ch4 import loopback

from .pageclient import FakePage, rows
from .test_capture_browser import collect, new_trial, press_done

ROOT = Path(__file__).resolve().parents[2]


wait_for = partial(loopback.wait_for, cap=20.0)  # a page's round trip under load takes seconds


def protocol(tmp_path, policy):
    data = yaml.safe_load((ROOT / "protocols" / "ch5_exp1_workspace.yaml").read_text())
    data["participants"] = {"kind": "human", "ids": ["P01"]}
    data["faults"] = {"policy": policy, "retries": 1}
    data["rig"] = {"format": 1, "name": "phone_page", "backend": "real", "devices": {"screen": {
        "plugin": "touchscreen", "options": {"port": 0, "announce": False, "screen_width_mm": 71.5, "url_file": str(tmp_path / "url"),
                                             "reconnect_s": 0.3}}}}
    return load_protocol(tmp_path / "p.yaml", text=yaml.safe_dump(data, sort_keys=False))


def write_and_finish(page, task):
    t0 = time.time() * 1000.0
    page.send({"type": "batch", "trial": task["trial"], "seq": 1,
               "samples": rows(4, t0) + [[t0 + 40, 110, 505, 0.5, 10, 10, 7, 2]]})
    page.expect("ack")
    page.send({"type": "done", "trial": task["trial"], "seq": 1})
    page.expect("wait")


@pytest.mark.parametrize("policy", ["retry", "skip"])
def test_a_page_away_too_long_is_a_fault_the_policy_handles(tmp_path, policy):
    store = tmp_path / "s.sqlite"
    handle = start_run(protocol(tmp_path, policy), store=store, headless=True)
    try:
        url = wait_for(lambda: (tmp_path / "url").is_file() and (tmp_path / "url").read_text().strip())
        page = FakePage(url)
        task = page.handshake()
        if task["type"] != "task":  # connected before the first trial was shown
            task = page.expect("task")
        t0 = time.time() * 1000.0
        page.send({"type": "batch", "trial": task["trial"], "seq": 1, "samples": rows(3, t0)})
        page.expect("ack")
        page.close()  # the phone's network goes, for longer than reconnect_s
        screen = handle.rig.devices["screen"]
        shown = wait_for(lambda: screen.shown not in (None, task["trial"]))  # the next attempt or trial is shown
        assert shown
        page = FakePage(url)  # back
        nxt = page.handshake()
        assert nxt["type"] == "task" and nxt["trial"] != task["trial"] and nxt["seq"] == 0 and nxt["trace"] == []
        write_and_finish(page, nxt)
        if policy == "retry":  # the first trial again (written now), then the second
            write_and_finish(page, page.expect("task"))
        assert handle.wait(timeout=30) == "done"
        page.close()
    finally:
        if handle.state.value not in ("done", "stopped", "aborted", "failed"):
            handle.stop("test over")
            handle.wait(timeout=30)
    rs = read_store(store)
    df = rs.trials(handle.run_id).sort_values(["index", "attempt"])
    events = rs.events(handle.run_id)
    faults = [e for e in events if e["kind"] == "fault"]
    assert faults and "disconnected" in faults[0]["message"]
    assert [e["kind"] for e in events].count("page-lost") >= 1
    attempts = [(int(i), str(st)) for i, st in zip(df["index"], df["status"])]
    if policy == "retry":  # the first trial's cut attempt kept, then the trial shown again and written
        assert attempts == [(0, "failed"), (0, "done"), (1, "done")]
    else:  # skipped: kept failed, the run went on
        assert attempts == [(0, "failed"), (1, "done")]


def test_a_connection_cut_under_the_finger_loses_nothing(browser, device):
    page = browser.new_page("phone")
    try:
        page.goto(device.url)
        device.present({"figure": "ellipse", "offset": (0.0, 380.0)}, WallClock())
        new_trial(page, "")
        geom = canvas_geometry(page)
        path = np.round(figure("ellipse").strokes[0][::8] + (0.0, 380.0))
        half = len(path) // 2
        before = device.server.connections
        page.touch("touchStart", *to_client(geom, *path[0]))
        for i, p in enumerate(path[1:], start=1):
            if i == half:
                device.server.drop_connection()  # mid-stroke: the samples meanwhile wait on the page
            page.touch("touchMove", *to_client(geom, *p))
        page.touch("touchEnd", *to_client(geom, *path[-1]))
        press_done(page)
        got = collect(device, device.done)
        assert device.server.connections > before  # it did reconnect
        xy = np.array([[s["x"], s["y"]] for s in got])
        assert len(got) == len(path) + 1 and device.server.refused == 0
        np.testing.assert_allclose(xy[:-1], path, atol=1e-3)  # every sample, once, in order
        assert [k for k, _ in device.events()][-2:] == ["page-lost", "page-connected"]
    finally:
        page.close()

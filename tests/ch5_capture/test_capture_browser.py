"""The capture page end to end in headless Chromium (Debian's package, driven over CDP with trusted touch
events): a scripted finger traces a figure and the recorded samples are what was sent, in order, none
lost, on a phone and on a tablet; a real session of Experiment 1 runs through the engine and the
existing metrics, `softlab show`, `softlab compare` and `softlab report` read it unchanged."""

import json
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from cli_run import cli
from softlab.engine.runner import start_run
from softlab.hardware.clock import WallClock
from softlab.protocol.loader import load_protocol
from softlab.store.read import read_store
from softlab_plugins.methods.fingerpen.figures import figure
from softlab_plugins.sensors.touchscreen.browser import canvas_geometry, to_client

ROOT = Path(__file__).resolve().parents[2]


def new_trial(page, previous: str, timeout: float = 20.0) -> str:
    """Wait until the page shows a trial other than ``previous``; its (opaque) id."""
    return page.wait(f"(function(){{var t=document.body.getAttribute('data-trial'); "
                     f"return t && t !== {json.dumps(previous)} && t;}})()", timeout)


def press_done(page) -> None:
    page.wait("!document.getElementById('done').disabled")
    page.eval("document.getElementById('done').click(), 1")


def collect(device, until, timeout=20.0) -> list[dict]:
    got, end = [], time.monotonic() + timeout
    while not until() and time.monotonic() < end:
        got += device.poll()
        time.sleep(0.01)
    return got + device.poll()


@pytest.mark.parametrize("size", ["phone", "tablet"])
def test_a_traced_figure_is_recorded_as_sent_in_order_none_lost(browser, device, size):
    page = browser.new_page(size)
    try:
        page.goto(device.url)
        device.present({"figure": "triangle", "offset": (0.0, 380.0)}, WallClock())
        new_trial(page, "")
        geom = canvas_geometry(page)
        path = figure("triangle").strokes[0][::7] + (0.0, 380.0)  # the displaced copy: in the lower area
        rng = np.random.default_rng(15)
        path = np.round(path + rng.normal(0.0, 2.0, path.shape))  # a finger is not on the line
        path = path[np.r_[True, np.any(np.diff(path, axis=0) != 0, axis=1)]]  # a finger that stays fires no move
        sent = [to_client(geom, x, y) for x, y in path]
        n = page.stroke(sent, force=0.6, radius=5.0)
        press_done(page)
        got = collect(device, device.done)
        assert device.done() and device.server.refused == 0
        assert len(got) == n  # touch-down, every move, the lift
        xy = np.array([[s["x"], s["y"]] for s in got])
        np.testing.assert_allclose(xy[:-1], path, atol=1e-3)  # in figure px, in the order sent
        np.testing.assert_allclose(xy[-1], path[-1], atol=1e-3)
        assert {s["stroke"] for s in got} == {0}
        t = np.array([s["t"] for s in got])
        assert np.all(np.diff(t) >= 0)
        assert all(s["pressure"] == pytest.approx(0.6, abs=1e-6) for s in got[:-1])
        assert all(s["width"] == pytest.approx(10.0 / geom["scale"], abs=1e-3) for s in got[:-1])
        scr = device.screen
        w, h = page.viewport
        assert (scr["width_px"], scr["height_px"], scr["canvas_scale"]) == (w, h, pytest.approx(geom["scale"]))
        assert scr["canvas_left_px"] == pytest.approx(geom["left"])
    finally:
        page.close()


def write_word(page, geom, sx: float, sy: float) -> int:
    """CIAO as its five strokes, scaled about the box's centre: the number of touch events sent."""
    fig = figure("ciao")
    bx, by, bw, bh = fig.box
    c = np.array([bx + bw / 2, by + bh / 2])
    n = 0
    for s in fig.strokes:
        pts = np.round((s[::16] - c) * (sx, sy) + c, 1)
        n += page.stroke([to_client(geom, x, y) for x, y in pts])
    return n


def test_the_same_physical_word_gives_the_same_mm_on_a_phone_and_a_tablet(browser):
    # the word written 52 mm wide and 21 mm tall on a 71.5 mm phone at DPR 3 and on a 160 mm tablet at DPR 2:
    # their figure px differ (0.183 and 0.195 mm each), the metrics in mm must not
    from softlab_plugins.methods.fingerpen.metrics import mm_per_px_of, trial_metrics
    from softlab_plugins.sensors.touchscreen.plugin import TouchscreenOptions
    from softlab_plugins.sensors.touchscreen.real import RealTouchscreen

    fig = figure("ciao")
    bx, by, bw, bh = fig.box
    c = np.array([bx + bw / 2, by + bh / 2])
    pts = np.concatenate([s[::16] for s in fig.strokes])
    unit = (pts - c) / (pts.max(0) - pts.min(0))  # the word's shape, 1 × 1 about its centre
    want_mm = np.array([52.0, 21.0])
    got: dict[str, dict] = {}
    for size, width_mm in (("phone", 71.5), ("tablet", 160.0)):
        device = RealTouchscreen(TouchscreenOptions(port=0, announce=False, reconnect_s=30,
                                                    screen_width_mm=width_mm))
        page = browser.new_page(size)
        try:
            page.goto(device.url)
            device.present({"figure": "ciao", "offset": (0.0, 0.0)}, WallClock())
            new_trial(page, "")
            geom = canvas_geometry(page)
            k = width_mm / min(page.viewport) * geom["scale"]  # mm per figure px on this screen
            n = page.stroke([to_client(geom, x, y) for x, y in unit * want_mm / k + c])
            press_done(page)
            rows = collect(device, device.done)
            assert len(rows) == n and device.server.refused == 0
            touch = {key: np.array([r[key] for r in rows], float) for key in ("t", "x", "y", "stroke", "pointer")}
            scr = device.screen
            assert scr["mm_per_px"] == pytest.approx(k)
            got[size] = {"px": trial_metrics(touch, "ciao"), "mm": trial_metrics(touch, "ciao", None,
                                                                                mm_per_px_of(scr))}
        finally:
            page.close()
            device.close()
    phone, tablet = got["phone"], got["tablet"]
    assert tablet["px"]["width"] < 0.97 * phone["px"]["width"]  # in figure px the two screens disagree
    for m in (phone, tablet):  # in mm both are the word as written (a touch lands within 0.1 px)
        assert m["mm"]["width"] == pytest.approx(want_mm[0], abs=0.05)
        assert m["mm"]["height"] == pytest.approx(want_mm[1], abs=0.05)


def real_protocol(tmp_path: Path) -> Path:
    data = yaml.safe_load((ROOT / "protocols" / "ch5_exp1_workspace.yaml").read_text())
    data["participants"] = {"kind": "human", "ids": ["P01", "P02", "P03"]}
    data["rig"] = {"format": 1, "name": "phone_page", "backend": "real", "devices": {"screen": {
        "plugin": "touchscreen", "options": {"port": 0, "announce": False, "url_file": str(tmp_path / "url"),
                                             "screen_width_mm": 71.5}}}}
    path = tmp_path / "exp1_real.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_a_real_session_runs_and_compare_and_report_read_it(browser, tmp_path, capsys):
    store = tmp_path / "s.sqlite"
    loaded = load_protocol(real_protocol(tmp_path))
    handle = start_run(loaded, store=store, headless=True)
    page = browser.new_page("phone")
    sent: list[int] = []
    try:
        url = None
        end = time.monotonic() + 20
        while url is None and time.monotonic() < end:
            url = (tmp_path / "url").read_text().strip() if (tmp_path / "url").is_file() else None
            time.sleep(0.02)
        page.goto(url)
        rng = np.random.default_rng(55)
        trial = ""
        geom = None
        for i in range(len(handle.schedule.trials)):
            trial = new_trial(page, trial)
            geom = geom or canvas_geometry(page)
            spec = handle.schedule.trials[i]
            smaller = 0.85 if spec.levels["posture"] == "fingerpen" else 1.0
            sent.append(write_word(page, geom, smaller * rng.uniform(0.8, 1.1), smaller * rng.uniform(0.8, 1.1)))
            press_done(page)
        assert handle.wait(timeout=60) == "done"
    finally:
        if handle.state.value not in ("done", "stopped", "aborted", "failed"):
            handle.stop("test over")
            handle.wait(timeout=30)
        page.close()
    rid = handle.run_id
    rs = read_store(store)
    df = rs.trials(rid)
    assert len(df) == 6 and (df["status"] == "done").all() and df["success"].all()
    assert df["m.width"].notna().all() and df["m.height"].notna().all()
    for i in range(6):
        touch = rs.stream(rid, "touch", index=i)
        assert {"t", "x", "y", "stroke", "pointer", "pressure", "width", "height"} <= set(touch.columns)
        assert len(touch) == sent[i] and touch["stroke"].max() == 4  # five strokes, none lost
    for r in rs.trial_rows(rid):  # what converts the samples, recorded with each trial
        scr = r["data"]["screen"]
        assert scr["backend"] == "real" and (scr["width_px"], scr["height_px"]) == page.viewport
        assert scr["device_pixel_ratio"] == 3.0 and scr["canvas_scale"] == 1.0 and scr["refused_messages"] == 0
        assert scr["mm_per_px"] == pytest.approx(71.5 / 390)  # the screen's 71.5 mm over its 390 CSS px
        assert "fingerpen" not in json.dumps(scr) and "ciao" not in json.dumps(scr)
    for i in range(6):  # the method's metrics are in mm: the stored trace's box times the screen's mm_per_px
        touch = rs.stream(rid, "touch", index=i)
        assert df["m.width"].iloc[i] == pytest.approx((touch["x"].max() - touch["x"].min()) * 71.5 / 390, rel=1e-9)
    fp = df[df["level.posture"] == "fingerpen"]["m.width"].to_numpy()
    ff = df[df["level.posture"] == "freefinger"]["m.width"].to_numpy()
    assert fp.mean() < ff.mean()  # the scripted FingerPen writes smaller
    code, out, err = cli(capsys, "compare", rid, "--metric", "width", "--within", "posture", "--paired-by",
                         "participant", "--levels", "fingerpen,freefinger", "--store", str(store), "--json")
    assert code == 0, err
    (row,) = json.loads(out)
    assert row["n"] == 3 and row["mean_diff"] < 0
    code, out, err = cli(capsys, "show", rid, "--store", str(store))
    assert code == 0 and "posture comparison" in out.lower(), err
    code, out, err = cli(capsys, "report", rid, "--store", str(store), "--out", str(tmp_path / "rep"),
                         "--format", "md")
    assert code == 0, err
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "Fig. 5.4" in md and list((tmp_path / "rep").rglob("*.png"))


def test_a_finger_slipping_off_the_canvas_of_a_landscape_tablet_is_recorded(browser, device):
    # the canvas captures the pointer: a finger that slides off it keeps streaming, with coordinates beyond the
    # canvas, as far as the screen's edge (here 400 CSS px left of a centred canvas: more than one canvas' width
    # in figure px); such a batch must be taken, else every later one is out of order and "Done" never arrives
    page = browser.new_page((1180, 820, 2.0))
    try:
        page.goto(device.url)
        device.present({"figure": "triangle", "offset": (0.0, 380.0)}, WallClock())
        new_trial(page, "")
        geom = canvas_geometry(page)
        start = to_client(geom, 120.0, 600.0)
        sent = [start, (start[0] - 60.0, start[1]), (2.0, start[1]), (1178.0, start[1] + 10.0), start]
        n = page.stroke(sent, force=0.5, radius=5.0)
        press_done(page)
        got = collect(device, device.done)
        assert device.done() and device.server.refused == 0, device.server.last_refused
        assert len(got) == n
        xs = [s["x"] for s in got]
        assert xs[2] == pytest.approx((2.0 - geom["left"]) / geom["scale"], abs=0.05)  # touches: ~0.01 px steps
        assert xs[2] < -390.0 and xs[3] > 2 * 390.0  # beyond one canvas around it
    finally:
        page.close()


def test_the_lan_page_starts_in_chromium_over_https_and_records(tmp_path):
    # --lan: HTTPS with the certificate made on first use (Chromium told to accept it, as a phone's user does
    # once) and the token on every request: the page's script runs, connects and records a traced stroke
    from softlab_plugins.sensors.touchscreen.browser import Browser
    from softlab_plugins.sensors.touchscreen.plugin import TouchscreenOptions
    from softlab_plugins.sensors.touchscreen.real import RealTouchscreen

    from .conftest import need_chromium

    d = RealTouchscreen(TouchscreenOptions(port=0, announce=False, lan=True, lan_host="127.0.0.2",
                                           cert_dir=str(tmp_path / "certs")))
    try:
        with Browser(need_chromium(), extra_args=("--ignore-certificate-errors",)) as b:
            page = b.new_page("phone")
            page.goto(d.url)
            d.present({"figure": "ciao", "offset": (0.0, 0.0)}, WallClock())
            new_trial(page, "")
            assert page.eval("location.protocol") == "https:"
            geom = canvas_geometry(page)
            n = page.stroke([to_client(geom, 60.0 + 4 * i, 400.0 + i) for i in range(20)])
            press_done(page)
            got = collect(d, d.done)
            assert d.done() and len(got) == n and d.server.refused == 0
    finally:
        d.close()


# two fingers down, then one pointermove each with two coalesced samples whose times interleave (A1 < B1 < A2 <
# B2), then both lift: Chromium delivers a frame's samples per pointer, A's then B's. Synthetic events (CDP's
# touches carry no coalesced samples); each sample's timeStamp is its creation, 3 ms apart
TWO_FINGERS = """(function(){var c=document.getElementById('task'); var r=c.getBoundingClientRect();
function ev(type, id, x, y, co){var o={pointerId: id, pointerType: 'touch', isPrimary: id === 1, bubbles: true,
  cancelable: true, clientX: r.left + x, clientY: r.top + y, pressure: 0.5, width: 10, height: 10};
  if (co) o.coalescedEvents = co; return new PointerEvent(type, o);}
function tick(){var t = performance.now(); while (performance.now() < t + 3) {}}
c.dispatchEvent(ev('pointerdown', 1, 100, 500)); tick(); c.dispatchEvent(ev('pointerdown', 2, 200, 500)); tick();
var a1 = ev('pointermove', 1, 101, 501); tick(); var b1 = ev('pointermove', 2, 201, 501); tick();
var a2 = ev('pointermove', 1, 102, 502); tick(); var b2 = ev('pointermove', 2, 202, 502); tick();
c.dispatchEvent(ev('pointermove', 1, 102, 502, [a1, a2])); c.dispatchEvent(ev('pointermove', 2, 202, 502, [b1, b2]));
tick(); c.dispatchEvent(ev('pointerup', 1, 102, 502)); tick(); c.dispatchEvent(ev('pointerup', 2, 202, 502));
return a2.getCoalescedEvents ? 1 : 0;})()"""


def test_two_fingers_coalesced_samples_are_sent_in_time_order(browser, device):
    page = browser.new_page("phone")
    try:
        page.goto(device.url)
        device.present({"figure": "ciao", "offset": (0.0, 0.0)}, WallClock())
        new_trial(page, "")
        canvas_geometry(page)
        page.eval(TWO_FINGERS)
        press_done(page)
        got = collect(device, device.done)
        assert device.done() and device.server.refused == 0, device.server.last_refused
        assert [(s["pointer"], s["x"]) for s in got] == [(1, 100.0), (2, 200.0), (1, 101.0), (2, 201.0),
                                                         (1, 102.0), (2, 202.0), (1, 102.0), (2, 202.0)]
        assert np.all(np.diff([s["t"] for s in got]) >= 0)
        assert [s["stroke"] for s in got] == [0, 1, 0, 1, 0, 1, 0, 1]
    finally:
        page.close()


def test_a_second_page_takes_over_and_the_first_stays_away(browser, device):
    # the page open twice (two tabs, the operator's laptop and the phone): the newer one takes over; the older
    # must not reconnect, or each replaces the other a few times a second and the run's events fill up
    first, second = browser.new_page("phone"), browser.new_page("phone")
    try:
        first.goto(device.url)
        first.wait("document.getElementById('message').textContent.indexOf('wait') >= 0")
        second.goto(device.url)
        first.wait("document.getElementById('message').textContent.indexOf('another screen') >= 0")
        device.present({"figure": "ciao", "offset": (0.0, 0.0)}, WallClock())
        new_trial(second, "")
        time.sleep(1.5)  # the older page's reconnections, had it made any, would show here (0.25 s apart)
        assert device.server.connections == 2
        assert first.eval("document.body.getAttribute('data-trial') || ''") == ""
        first.call("Page.reload")  # a reload takes over again
        new_trial(first, "")
        assert device.server.connections == 3
    finally:
        first.close()
        second.close()

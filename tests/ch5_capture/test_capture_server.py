"""The capture page's server without a browser: only the page's own files are served, a refused message
harms nothing, a lost page resumes its trial (or, away too long, is a device fault), and the LAN mode (on
127.0.0.x only) refuses a request without the run's token and serves one with it over TLS."""

import http.client
import json
import ssl
import time
from functools import partial
from pathlib import Path

import numpy as np
import pytest
import yaml
from websockets.exceptions import ConnectionClosed, InvalidStatus

from softlab.errors import DeviceFault, SoftlabError
from softlab.hardware.clock import WallClock
from softlab_plugins.sensors.touchscreen import messages as M
from softlab_plugins.sensors.touchscreen.plugin import TouchscreenOptions
from softlab_plugins.sensors.touchscreen.real import RealTouchscreen

from cli_run import cli

from tests.ch4 import loopback

from .pageclient import FakePage, rows

ROOT = Path(__file__).resolve().parents[2]


wait_for = partial(loopback.wait_for, cap=10.0)  # a page's round trip under load takes seconds


def get(port, path, host=None, conn=None):
    c = conn or http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    c.putrequest("GET", path, skip_host=True)
    c.putheader("Host", host or f"127.0.0.1:{port}")
    c.endheaders()
    r = c.getresponse()
    return r.status, r.read(), dict(r.getheaders())


@pytest.mark.parametrize("path", ["/../plugin.py", "/%2e%2e/plugin.py", "/page/capture.js", "/server.py",
                                  "/..%2fserver.py", "//etc/passwd", "/capture.js/../../real.py", "/control",
                                  "/index.html%00.js"])
def test_no_path_outside_the_pages_files(device, path):
    status, body, _ = get(device.server.port, path)
    assert status == 404 and b"import" not in body


def test_the_page_and_its_files_are_served_with_a_strict_policy(device):
    status, body, headers = get(device.server.port, "/")
    assert status == 200 and b"capture.js" in body
    assert "script-src 'self'" in headers["Content-Security-Policy"]
    # the socket's own origin named besides 'self': WebKit (iOS) did not match ws:// to 'self' (bug 201591)
    port = device.server.port
    assert f"connect-src 'self' ws://127.0.0.1:{port} ws://localhost:{port};" in headers["Content-Security-Policy"]
    status, body, headers = get(device.server.port, "/capture.js")
    assert status == 200 and headers["Content-Type"].startswith("text/javascript") and b"getCoalescedEvents" in body


def test_another_host_name_is_refused(device):
    assert get(device.server.port, "/", host="evil.example:80")[0] == 421


def test_a_cross_origin_socket_is_refused(device):
    with pytest.raises(InvalidStatus):
        FakePage(device.url, origin="http://evil.example")


def start_trial(device, figure="triangle"):
    clock = WallClock()
    device.present({"figure": figure, "offset": (0.0, 380.0)}, clock)
    page = FakePage(device.url)
    task = page.handshake()
    assert task["type"] == "task"
    return page, task, clock


def test_the_page_sees_geometry_only(device):
    page, task, _ = start_trial(device)
    text = json.dumps(task)
    assert set(task) == {"type", "trial", "kind", "strokes", "box", "offset", "area", "seq", "trace"}
    for word in ("triangle", "fingerpen", "freefinger", "posture", "figure", "err"):
        assert word not in text
    page.close()


def test_refused_messages_harm_nothing_and_the_page_cannot_reach_the_operator(device):
    page, task, _ = start_trial(device)
    t0 = time.time() * 1000.0
    page.send({"type": "batch", "trial": task["trial"], "seq": 1, "samples": rows(3, t0)})
    assert page.expect("ack")["seq"] == 1
    for bad in ['{"type": "pause"}', '{"type": "stop", "reason": "x"}', '{"type": "estop"}',
                '{"type": "ready"}', '{"type": "verdict", "index": 0, "success": true}',
                json.dumps({"type": "batch", "trial": task["trial"], "seq": 2,
                            "samples": [[time.time() * 1000, float("nan"), 1, 0.5, 1, 1, 7, 1]]}),
                json.dumps({"type": "batch", "trial": task["trial"], "seq": 5, "samples": rows(2, first=False)}),
                json.dumps({"type": "batch", "trial": "someothertrial", "seq": 2, "samples": rows(2)}),
                "not json"]:
        page.send(bad)
        assert page.expect("refused")["seq"] == 1
    assert device.server.refused == 9
    page.send({"type": "batch", "trial": task["trial"], "seq": 1, "samples": rows(3, t0)})  # a replay
    assert page.expect("ack")["seq"] == 1
    page.send({"type": "batch", "trial": task["trial"], "seq": 2, "samples": rows(2, t0 + 100, first=False)})
    assert page.expect("ack")["seq"] == 2
    assert len(wait_for(lambda: device.server._taken if len(device.server._taken) == 5 else None)) == 5
    assert [s["x"] for s in device.poll()] == [100.0, 101.0, 102.0, 100.0, 101.0]
    page.close()


def test_an_oversized_frame_closes_that_connection_only(device):
    page, task, _ = start_trial(device)
    t0 = time.time() * 1000.0
    page.send({"type": "batch", "trial": task["trial"], "seq": 1, "samples": rows(2, t0)})
    page.expect("ack")
    page.send("x" * (M.MAX_MESSAGE + 10))
    with pytest.raises(ConnectionClosed) as e:
        page.expect("ack")
    assert e.value.rcvd is not None and e.value.rcvd.code == 1009
    again = FakePage(device.url)
    task2 = again.handshake()
    assert task2["trial"] == task["trial"] and task2["seq"] == 1 and len(task2["trace"]) == 2  # it resumes
    again.send({"type": "batch", "trial": task["trial"], "seq": 2, "samples": rows(1, t0 + 100, first=False, x0=150)})
    again.expect("ack")
    again.send({"type": "done", "trial": task["trial"], "seq": 2})
    assert again.expect("wait")
    assert wait_for(device.done)
    assert [s["x"] for s in device.poll()] == [100.0, 101.0, 150.0]
    again.close()


def test_a_page_away_too_long_is_a_device_fault_and_a_quick_return_resumes():
    d = RealTouchscreen(TouchscreenOptions(port=0, announce=False, reconnect_s=0.3))
    try:
        page, task, _ = start_trial(d)
        page.send({"type": "batch", "trial": task["trial"], "seq": 1, "samples": rows(2)})
        page.expect("ack")
        page.close()
        assert wait_for(lambda: not d.server.connected)
        assert [k for k, _ in d.events()] == ["page-connected", "page-lost"]
        back = FakePage(d.url)  # back within reconnect_s: the same trial, nothing lost
        assert back.handshake()["seq"] == 1
        assert len(d.poll()) == 2
        back.close()
        assert wait_for(lambda: d.server.lost_for() > 0.4)
        with pytest.raises(DeviceFault, match="disconnected"):
            d.poll()
    finally:
        d.close()


def test_a_loopback_host_unless_lan():
    with pytest.raises(ValueError, match="lan: true"):
        TouchscreenOptions(host="0.0.0.0")
    with pytest.raises(ValueError, match="not an IP address"):
        TouchscreenOptions(lan=True, lan_host="a b")
    assert TouchscreenOptions(host="127.0.0.3").host == "127.0.0.3"


def test_lan_mode_needs_the_token_and_serves_tls(tmp_path):
    d = RealTouchscreen(TouchscreenOptions(port=0, announce=False, lan=True, lan_host="127.0.0.2",
                                           cert_dir=str(tmp_path / "certs"), url_file=str(tmp_path / "url")))
    try:
        url = d.url
        assert url.startswith("https://127.0.0.2:") and "?token=" in url
        assert (tmp_path / "url").read_text().strip() == url
        assert oct((tmp_path / "certs" / "capture-key.pem").stat().st_mode & 0o777) == "0o600"
        token = url.split("token=")[1]
        ctx = ssl.create_default_context(cafile=str(tmp_path / "certs" / "capture-cert.pem"))
        port = d.server.port

        def tls_get(path, upgrade=False):
            c = http.client.HTTPSConnection("127.0.0.2", port, timeout=10, context=ctx)
            c.connect()  # the handshake verifies the certificate made on first use, for 127.0.0.2
            version = c.sock.version()
            c.putrequest("GET", path, skip_host=True)
            c.putheader("Host", f"127.0.0.2:{port}")
            if upgrade:  # a WebSocket opening handshake, as a browser sends it
                for k, v in (("Upgrade", "websocket"), ("Connection", "Upgrade"), ("Sec-WebSocket-Version", "13"),
                             ("Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ==")):
                    c.putheader(k, v)
            c.endheaders()
            r = c.getresponse()
            return r.status, r.read(), version

        assert tls_get("/")[0] == 403
        assert tls_get("/capture.js")[0] == 403
        assert tls_get("/?token=" + "x" * len(token))[0] == 403
        status, body, version = tls_get("/?token=" + token)
        assert status == 200 and b"capture.js" in body and version.startswith("TLS")
        # the socket needs the token too. Asked with http.client, not the websockets client: the server aborts a
        # refused TLS handshake's connection after its 403 (no close_notify), and the sync client's reader thread
        # then died on data after EOF now and then (1 in ~300), leaving the client waiting out open_timeout
        assert tls_get("/ws", upgrade=True)[0] == 403
        status, _, _ = tls_get("/ws?token=" + token, upgrade=True)
        assert status == 101  # the same request with the token opens the socket
        page = FakePage(url.replace("https", "wss"), ssl=ctx)
        assert page.handshake()["type"] == "wait"
        page.close()
        plain = http.client.HTTPConnection("127.0.0.2", port, timeout=10)  # no plain HTTP on the TLS port
        with pytest.raises((http.client.HTTPException, ConnectionError, OSError)):
            plain.request("GET", "/?token=" + token)
            plain.getresponse().read()
    finally:
        d.close()
    again = RealTouchscreen(TouchscreenOptions(port=0, announce=False, lan=True, lan_host="127.0.0.2",
                                               cert_dir=str(tmp_path / "certs")))
    try:  # the certificate made on first use is kept; the token is new for every run
        assert again.url.split("token=")[1] != token
        assert (tmp_path / "certs" / "capture-cert.pem").read_bytes() == ctx_cert_bytes(tmp_path)
    finally:
        again.close()


def ctx_cert_bytes(tmp_path):
    return (tmp_path / "certs" / "capture-cert.pem").read_bytes()


def test_given_certificate_files_must_load(tmp_path):
    bad = tmp_path / "c.pem"
    bad.write_text("not a certificate")
    with pytest.raises(SoftlabError, match="cannot load"):
        RealTouchscreen(TouchscreenOptions(port=0, announce=False, lan=True, lan_host="127.0.0.2",
                                           cert_file=str(bad), key_file=str(bad)))
    with pytest.raises(SoftlabError, match="go together"):
        RealTouchscreen(TouchscreenOptions(port=0, announce=False, lan=True, lan_host="127.0.0.2",
                                           cert_file=str(bad)))


def test_run_lan_sets_the_option_of_the_devices_that_have_it(capsys, tmp_path):
    from softlab.cli.run import _serve_on_lan
    from softlab.protocol.loader import load_protocol

    data = yaml.safe_load((ROOT / "protocols" / "ch5_exp1_workspace.yaml").read_text())
    data["rig"] = {"format": 1, "name": "phone_page", "backend": "real", "devices": {"screen": {
        "plugin": "touchscreen", "options": {"port": 0, "announce": False, "screen_width_mm": 71.5}}}}
    loaded = load_protocol(tmp_path / "p.yaml", text=yaml.safe_dump(data, sort_keys=False))
    assert loaded.device_options["screen"].lan is False
    _serve_on_lan(loaded)
    assert loaded.device_options["screen"].lan is True
    code, out, err = cli(capsys, "run", ROOT / "protocols" / "ch2_guidance.yaml", "--lan", "--headless")
    assert code == 2 and "--lan: no device of this rig serves a page" in err and out == ""


def test_an_unwritable_url_file_is_a_clear_error(tmp_path):
    with pytest.raises(SoftlabError, match="url_file"):
        RealTouchscreen(TouchscreenOptions(port=0, announce=False, url_file=str(tmp_path / "no" / "such" / "url")))


def test_lan_mode_serves_the_pages_own_script_and_style_to_the_page(tmp_path):
    # a browser asks for capture.js and capture.css by the names in the HTML, without the page's query: each
    # reference must carry the token, or the page's script is refused (403) and the page never starts
    import re
    from urllib.parse import urljoin, urlsplit

    from softlab_plugins.sensors.touchscreen.server import PAGE_DIR

    d = RealTouchscreen(TouchscreenOptions(port=0, announce=False, lan=True, lan_host="127.0.0.2",
                                           cert_dir=str(tmp_path / "certs")))
    try:
        ctx = ssl.create_default_context(cafile=str(tmp_path / "certs" / "capture-cert.pem"))
        port = d.server.port

        def tls_get(path):
            c = http.client.HTTPSConnection("127.0.0.2", port, timeout=10, context=ctx)
            return get(port, path, host=f"127.0.0.2:{port}", conn=c)

        status, body, headers = tls_get(urlsplit(d.url).path + "?" + urlsplit(d.url).query)
        assert status == 200
        assert f"connect-src 'self' wss://127.0.0.2:{port};" in headers["Content-Security-Policy"]
        refs = re.findall(r'(?:src|href)="([^"]+)"', body.decode())
        assert {urlsplit(r).path for r in refs} == {"capture.css", "capture.js"}
        for ref in refs:
            u = urlsplit(urljoin(d.url, ref))
            status, got, headers = tls_get(u.path + "?" + u.query)
            assert status == 200, ref
            assert got == (PAGE_DIR / u.path.lstrip("/")).read_bytes()
    finally:
        d.close()


@pytest.mark.parametrize("t_ms", [1000.0, 0.0, 1e13, "a day ago", "a day ahead"])
def test_a_sample_time_far_from_the_trial_is_refused(device, t_ms):
    # a page's clock that is not the touch's (1970, the year 2286, a day off) must not become the run's times
    page, task, _ = start_trial(device, "ciao")
    now = time.time() * 1000.0
    t = {"a day ago": now - 86.4e6, "a day ahead": now + 86.4e6}.get(t_ms, t_ms)
    page.send({"type": "batch", "trial": task["trial"], "seq": 1, "samples": rows(3, t)})
    assert "time" in page.expect("refused")["why"]
    page.send({"type": "batch", "trial": task["trial"], "seq": 1, "samples": rows(3, now)})  # the same seq: taken
    assert page.expect("ack")["seq"] == 1
    got = wait_for(lambda: device.server._taken if len(device.server._taken) == 3 else None)
    assert len(got) == 3 and device.server.refused == 1
    page.close()


@pytest.mark.parametrize("w, h", [(820.0, 1180.0), (1180.0, 820.0)])
def test_mm_per_px_takes_the_screens_short_side_however_it_is_turned(w, h):
    # a maker's width is the short side; a turned Android device reports screen.width as its long side
    d = RealTouchscreen(TouchscreenOptions(port=0, announce=False, screen_width_mm=160.0))
    try:
        page = FakePage(d.url)
        page.handshake()
        page.send({"type": "hello", "screen": {**{k: 100.0 for k in M.SCREEN_KEYS}, "screen_w": w, "screen_h": h,
                                               "dpr": 2.0, "scale": 0.97}})
        wait_for(lambda: d.server.screen is not None)
        assert d.screen["mm_per_px"] == pytest.approx(160.0 / 820.0 * 0.97)
        page.close()
    finally:
        d.close()


def test_a_trials_first_refused_message_is_an_event_for_the_operator(device):
    # a refused batch stalls the page's later ones (out of order): the operator must see why, once a trial
    page, task, _ = start_trial(device, "ciao")
    device.events()
    now = time.time() * 1000.0
    for _ in range(3):
        page.send({"type": "batch", "trial": task["trial"], "seq": 1, "samples": rows(2, now, x0=1e5)})
        page.expect("refused")
    evs = device.events()
    assert [k for k, _ in evs] == ["page-refused"] and "off the canvas" in evs[0][1]
    assert device.server.refused == 3
    device.present({"figure": "ciao", "offset": (0.0, 0.0)}, WallClock())  # the next trial: told again
    task = page.expect("task")
    page.send({"type": "batch", "trial": task["trial"], "seq": 1, "samples": [[now, 1, 1, 2.0, 1, 1, 7, 0]]})
    page.expect("refused")
    assert [k for k, _ in device.events()] == ["page-refused"]
    page.close()


@pytest.mark.parametrize("twice", ["Host", "Origin"])
def test_a_repeated_header_is_a_bad_request_not_a_server_error(device, twice):
    port = device.server.port
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    c.putrequest("GET", "/ws" if twice == "Origin" else "/", skip_host=True)
    c.putheader("Host", f"127.0.0.1:{port}")
    c.putheader(twice, "http://evil.example:1" if twice == "Origin" else "evil.example:1")
    if twice == "Origin":
        c.putheader("Origin", f"http://127.0.0.1:{port}")
    c.endheaders()
    assert c.getresponse().status == 400  # was 500: the header lookup raised inside the server
    assert get(port, "/")[0] == 200


def test_a_page_on_another_device_is_timed_by_its_own_clock(device):
    # the participant moves to a second device whose clock is 2 min ahead and answers the probes more slowly:
    # the first device's offset (its round trip the shortest so far) must not time the second one's touches
    clock = WallClock()
    device.present({"figure": "ciao", "offset": (0.0, 0.0)}, clock)
    first = FakePage(device.url)
    task = first.handshake()
    t0 = time.time() * 1000.0
    first.send({"type": "batch", "trial": task["trial"], "seq": 1, "samples": rows(2, t0) + [[t0 + 20, 110, 505,
                                                                                           0.5, 10, 10, 7, 2]]})
    first.expect("ack")
    first.send({"type": "done", "trial": task["trial"], "seq": 1})
    first.expect("wait")
    device.poll()
    first.close()
    ahead = 120_000.0
    second = FakePage(device.url)
    while (m := second.recv())["type"] == "sync":
        time.sleep(0.05)  # a slower link: a longer round trip than the first device's
        second.send({"type": "sync", "n": m["n"], "page_ms": time.time() * 1000.0 + ahead})
    device.present({"figure": "ciao", "offset": (0.0, 0.0)}, clock)
    task = second.expect("task")
    t1 = time.time() * 1000.0 + ahead
    second.send({"type": "batch", "trial": task["trial"], "seq": 1, "samples": rows(3, t1)})
    assert second.expect("ack")["seq"] == 1
    got = []
    end = time.monotonic() + 10
    while len(got) < 3 and time.monotonic() < end:
        got += device.poll()
        time.sleep(0.01)
    assert len(got) == 3 and abs(got[0]["t"] - clock.now()) < 5.0  # the touch is now, not 2 min from now
    second.close()


def test_a_real_screen_without_its_size_is_one_clear_line_at_validation(capsys, tmp_path):
    # a browser reports CSS px only: without the screen's physical width a real trial's metrics cannot be in mm
    code, out, err = cli(capsys, "validate", ROOT / "protocols" / "ch5_exp1_workspace.yaml", "--backend", "real")
    assert code == 2 and "screen_width_mm" in err and "ruler" in err and "Traceback" not in err + out
    code, out, err = cli(capsys, "validate", ROOT / "protocols" / "ch5_exp1_workspace.yaml")
    assert code == 0, err  # the virtual phone needs no size: its metrics stay in figure px
    code, out, err = cli(capsys, "run", ROOT / "protocols" / "ch5_exp1_workspace.yaml", "--backend", "real",
                         "--headless", "--store", str(tmp_path / "s.sqlite"))
    assert code == 2 and "screen_width_mm" in err and "Traceback" not in err + out
    from softlab_plugins.sensors.touchscreen.plugin import Touchscreen

    with pytest.raises(SoftlabError, match="screen_width_mm"):  # a rig built without the loader checks too
        Touchscreen.build(TouchscreenOptions(port=0, announce=False), "real", None, "screen")


def test_lengths_are_mm_where_the_screen_says_its_size_and_the_virtual_phone_converts_alike():
    from softlab_plugins.methods.fingerpen.metrics import mm_per_px_of, trial_metrics
    from softlab_plugins.sensors.touchscreen.device import SimTouchscreen

    rng = np.random.default_rng(1515)
    x, y = rng.uniform(30.0, 360.0, 40), rng.uniform(60.0, 300.0, 40)
    touch = {"t": np.linspace(0.0, 2.0, 40), "x": x, "y": y + 380.0, "stroke": np.zeros(40), "pointer": np.zeros(40)}
    px = trial_metrics(touch, "triangle", (0.0, 380.0))
    mm = trial_metrics(touch, "triangle", (0.0, 380.0), 0.25)
    for k in ("mean_err", "max_err", "std_err"):
        assert mm[k] == pytest.approx(px[k] * 0.25, rel=1e-9) and px[k] > 1.0
    assert mm["time"] == px["time"] and mm["samples"] == px["samples"]
    word = trial_metrics({**touch, "y": y}, "ciao", None, 0.25)
    assert word["width"] == pytest.approx(0.25 * (x.max() - x.min()), rel=1e-9)
    sim = SimTouchscreen(TouchscreenOptions(width_px=390, height_px=844, screen_width_mm=71.5))
    assert sim.screen["mm_per_px"] == pytest.approx(71.5 / 390)
    assert "mm_per_px" not in SimTouchscreen(TouchscreenOptions()).screen  # no size given: figure px
    assert mm_per_px_of({}) is None
    for bad in (float("nan"), float("inf"), 0.0, -1.0):
        with pytest.raises(SoftlabError, match="mm_per_px"):
            mm_per_px_of({"mm_per_px": bad})

"""The rehearsal servers (`softlab sim netft`, `softlab sim rosbridge`) against the public formats, by hand.

Every byte here is written from the specifications (ATI Net F/T RDT, the
rosbridge v2 protocol), not with the plugin's own struct formats or message
helpers, so that a simulator and a client written by the same hands cannot
share a misreading. The last test rehearses a short real-backend session
against the servers started as subprocesses.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
import urllib.request
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from softlab_plugins.methods.cooperative_grasp.rehearsal import (
    ArmModel,
    CalibrationServer,
    RdtSimulator,
    RosbridgeServer,
)

from .loopback import wait_for


def int32(b: bytes) -> int:
    return int.from_bytes(b, "big", signed=True)


def uint32(b: bytes) -> int:
    return int.from_bytes(b, "big", signed=False)


@pytest.fixture
def udp():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(5.0)
    yield s
    s.close()


def test_rdt_start_request_gives_36_byte_records_decoded_by_hand(udp):
    # 1 N, -2 N, 3.5 N, 0.1 N·m, -0.05 N·m, 0.025 N·m at 1e6 counts per unit
    sim = RdtSimulator(source=lambda: [1.0, -2.0, 3.5, 0.1, -0.05, 0.025], cpf=1e6, cpt=1e6, max_records=None,
                       rate_hz=500)
    try:
        udp.sendto(bytes([0x12, 0x34, 0x00, 0x02, 0x00, 0x00, 0x00, 0x00]), ("127.0.0.1", sim.port))
        first, _ = udp.recvfrom(256)
        second, _ = udp.recvfrom(256)
        assert len(first) == 36 and len(second) == 36
        assert uint32(first[0:4]) == 1 and uint32(second[0:4]) == 2  # rdt_sequence, from 1
        assert uint32(first[8:12]) == 0  # status: no error
        fx, fy, fz, tx, ty, tz = (int32(first[12 + 4 * i:16 + 4 * i]) for i in range(6))
        assert (fx, fy, fz, tx, ty, tz) == (1000000, -2000000, 3500000, 100000, -50000, 25000)
        # stop: 12 34 00 00 00 00 00 00
        udp.sendto(bytes([0x12, 0x34, 0, 0, 0, 0, 0, 0]), ("127.0.0.1", sim.port))
        assert wait_for(lambda: not sim.streaming)
    finally:
        sim.close()


def test_rdt_counted_request_sends_that_many_and_bias_zeroes(udp):
    sim = RdtSimulator(source=lambda: [4.0, 0, 0, 0, 0, 0], max_records=None, rate_hz=500)
    try:
        udp.sendto(bytes([0x12, 0x34, 0x00, 0x02, 0x00, 0x00, 0x00, 0x05]), ("127.0.0.1", sim.port))
        got = [udp.recvfrom(256)[0] for _ in range(5)]
        assert [uint32(r[0:4]) for r in got] == [1, 2, 3, 4, 5]
        assert wait_for(lambda: not sim.streaming) and sim.sent == 5
        # set bias (0x42), then an endless stream: the sensor reads zero
        udp.sendto(bytes([0x12, 0x34, 0x00, 0x42, 0, 0, 0, 0]), ("127.0.0.1", sim.port))
        udp.sendto(bytes([0x12, 0x34, 0x00, 0x02, 0, 0, 0, 0]), ("127.0.0.1", sim.port))
        rec, _ = udp.recvfrom(256)
        assert int32(rec[12:16]) == 0
        # a request with another header or length is ignored
        n = sim.sent
        udp.sendto(bytes([0x12, 0x34, 0, 0, 0, 0, 0]), ("127.0.0.1", sim.port))
        udp.sendto(bytes([0x43, 0x21, 0, 0, 0, 0, 0, 0]), ("127.0.0.1", sim.port))
        assert wait_for(lambda: sim.sent > n + 3) and sim.streaming
    finally:
        sim.close()


def test_calibration_xml_over_http():
    srv = CalibrationServer(cpf=1000000, cpt=1000, port=0)
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{srv.port}/netftapi2.xml", timeout=5) as resp:
            root = ET.fromstring(resp.read())
        assert root.tag == "netft"
        assert float(root.findtext("cfgcpf")) == 1e6 and float(root.findtext("cfgcpt")) == 1e3
    finally:
        srv.close()


def test_rosbridge_ops_by_hand_twists_in_poses_out():
    from websockets.sync.client import connect

    arm = ArmModel(command_timeout_s=5.0)
    srv = RosbridgeServer(arm=arm, pose_rate_hz=200)
    try:
        with connect(f"ws://127.0.0.1:{srv.port}") as ws:
            # publishing on a topic no one advertised: the server cannot know its type
            ws.send('{"op": "publish", "topic": "/cmd", "msg": {}}')
            status = json.loads(ws.recv(timeout=5))
            assert status["op"] == "status" and status["level"] == "error"
            ws.send('{"op": "advertise", "id": "a1", "topic": "/cmd", "type": "geometry_msgs/TwistStamped"}')
            ws.send('{"op": "publish", "topic": "/cmd", "msg": {"header": {"frame_id": "base"}, '
                    '"twist": {"linear": {"x": 0.1, "y": 0.0, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0, "z": 0.0}}}}')
            assert wait_for(lambda: arm.twists == 1)
            ws.send('{"op": "subscribe", "id": "s1", "topic": "/ee_pose", "type": "geometry_msgs/PoseStamped"}')
            xs = []
            while len(xs) < 3:
                msg = json.loads(ws.recv(timeout=5))
                if msg.get("op") == "publish":
                    assert msg["topic"] == "/ee_pose"
                    pose = msg["msg"]["pose"]
                    assert pose["orientation"] == {"w": 1.0, "x": 0.0, "y": 0.0, "z": 0.0}
                    xs.append(pose["position"]["x"])
            assert xs[0] > 0 and xs == sorted(xs)  # moving along +x
            ws.send('{"op": "unsubscribe", "id": "s1", "topic": "/ee_pose"}')
            ws.send('{"op": "unadvertise", "id": "a1", "topic": "/cmd"}')
            assert wait_for(lambda: srv.ops and srv.ops[-1]["op"] == "unadvertise")
            assert wait_for(lambda: not any(srv.subscriptions.values()))
            ws.send('{"op": "publish", "topic": "/cmd", "msg": {}}')  # no longer advertised
            while True:
                msg = json.loads(ws.recv(timeout=5))
                if msg.get("op") == "status":
                    break
            assert msg["level"] == "error"
    finally:
        srv.close()


def test_a_bad_twist_is_an_error_status_and_does_not_move_the_arm():
    from websockets.sync.client import connect

    arm = ArmModel()
    srv = RosbridgeServer(arm=arm)
    try:
        with connect(f"ws://127.0.0.1:{srv.port}") as ws:
            ws.send('{"op": "advertise", "topic": "/cmd", "type": "geometry_msgs/TwistStamped"}')
            ws.send('{"op": "publish", "topic": "/cmd", "msg": {"twist": {"linear": {"x": NaN, "y": 0, "z": 0}, '
                    '"angular": {"x": 0, "y": 0, "z": 0}}}}')
            msg = json.loads(ws.recv(timeout=5))
            assert msg["op"] == "status" and "finite" in msg["msg"]
        assert arm.twists == 0
    finally:
        srv.close()


def test_sim_rejects_bad_flags_with_one_line(capsys):
    from softlab.cli.app import main

    for argv in (["sim", "netft", "--rate", "nan"], ["sim", "rosbridge", "--host", "0.0.0.0"],
                 ["sim", "netft", "--displacement", "1,2"], ["sim", "rosbridge", "--port", "70000"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        err = capsys.readouterr().err
        assert exc.value.code == 2 and "Traceback" not in err and err.startswith("error:"), (argv, err)


# -- a rehearsed session ---------------------------------------------------------------------
def free_port(kind=socket.SOCK_STREAM) -> int:
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def softlab(*args) -> list[str]:
    return [sys.executable, "-c", "from softlab.cli.app import main; main()", *args]


def wait_line(proc, prefix):
    line = proc.stdout.readline()
    assert line.startswith(prefix), (line, proc.stderr.read() if proc.poll() is not None else "")
    return line


def test_a_real_backend_session_against_the_sim_servers(tmp_path):
    """A reduced ch. 4 protocol (task x over 5 cm, SP and EP) with --backend real against `softlab sim` servers.

    The rig file points the real options at the servers' ports; both trials must
    run to an outcome, the second after the rest that stopped the RDT stream,
    and the arm must have been dragged along +x by the rehearsal's operator.
    """
    ws_port, rdt_port, http_port = free_port(), free_port(socket.SOCK_DGRAM), free_port()
    (tmp_path / "rig.yaml").write_text(f"""format: 1
name: rehearsal
backend: sim
devices:
  arm:
    plugin: velocity_arm
    options:
      real: {{url: "ws://127.0.0.1:{ws_port}", pose_topic: /ee_pose, publish_rate_hz: 100, command_timeout_s: 0.5}}
  ft:
    plugin: ati_netft
    options:
      real: {{host: 127.0.0.1, port: {rdt_port}, fetch_calibration: true, http_port: {http_port}, stale_timeout_s: 1.0}}
""")
    proto = tmp_path / "p.yaml"
    proto.write_text("""format: 1
name: ch4_rehearsal
rig: rig.yaml
method:
  plugin: cooperative_transport
  options:
    rate_hz: 100
    controller: {rate_hz: 100, stale_cycles: 50}
    timeout_s: 20
    place_hold_s: 0.3
    place_tolerance: 0.04
    tasks:
      x: {displacement: [0.05, 0, 0]}
variables:
  task: {levels: [x]}
  controller: {levels: [sp, ep]}
participants: {kind: virtual, count: 1, model: {skill: skilled}}
phases:
  - name: characterization
    cross: [task, controller]
    repetitions: 1
    order: sequential
metrics:
  - plugin: cooperative_transport_metrics
streams:
  plate: {rate_hz: 100}
  status: {rate_hz: 100}
safety:
  max_linear_velocity: 0.25
  max_force: 60
faults: {policy: skip, retries: 0}
""")
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    procs = []
    try:
        ros = subprocess.Popen(softlab("sim", "rosbridge", "--port", str(ws_port), "--duration", "120"),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        procs.append(ros)
        wait_line(ros, f"rosbridge: ws://127.0.0.1:{ws_port}")
        ft = subprocess.Popen(softlab("sim", "netft", "--port", str(rdt_port), "--http-port", str(http_port),
                                      "--pose-from", f"ws://127.0.0.1:{ws_port}", "--displacement", "0.05,0,0",
                                      "--duration", "120"),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        procs.append(ft)
        wait_line(ft, f"netft: RDT udp://127.0.0.1:{rdt_port}")
        store = tmp_path / "s.sqlite"
        run = subprocess.run(softlab("run", str(proto), "--backend", "real", "--store", str(store)),
                             capture_output=True, text=True, timeout=120, env=env)
        assert "Traceback" not in run.stderr, run.stderr
        from softlab.store.read import read_store

        st = read_store(store)
        (r,) = st.runs()
        assert r["backend"] == "real" and r["status"] == "done" and r["n_finished"] == 2, (r, run.stderr)
        trials = st.trials(r["id"])
        assert len(trials) == 2
        plate = st.stream(r["id"], "plate")
        # the operator dragged the box along +x and the controller followed, in at least one trial
        moved = [float(plate[plate["index"] == i]["x"].max() - plate[plate["index"] == i]["x"].iloc[0]) for i in (0, 1)]
        assert max(moved) > 0.025, (moved, trials[["outcome"]])
        # both trials saw contact: the second one after the stream restarted
        states = [e for e in st.events(r["id"]) if e["kind"] == "state" and e["message"] == "contact"]
        assert len(states) == 2, trials[["outcome"]]
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
            p.stdout.close()
            p.stderr.close()

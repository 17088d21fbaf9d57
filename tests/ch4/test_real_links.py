"""The ch. 4 real links under hostile input: every rosbridge message checked, dead links and threads are faults.

A pose message without ``orientation`` used to kill the rosbridge thread with
a KeyError while ``command_twist`` kept being accepted and nothing was
published. Waits poll for a condition with a generous cap; nothing is timed.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from softlab.cli.app import main
from softlab.errors import DeviceFault
from softlab_plugins.arms.velocity_arm import RosbridgeArmOptions, RosbridgeVelocityArm
from softlab_plugins.rosbridge import check_ws_url
from softlab_plugins.sensors.netft import NetFTReal, NetFTRealOptions, check_host
from softlab_plugins.methods.cooperative_grasp.rehearsal import RdtSimulator, RosbridgeServer

from .loopback import wait_for

GOOD_POSE = {"header": {}, "pose": {"position": {"x": 0.1, "y": 0.2, "z": 0.3},
                                    "orientation": {"w": 1.0, "x": 0.0, "y": 0.0, "z": 0.0}}}


@pytest.fixture
def link():
    srv = RosbridgeServer()
    arm = RosbridgeVelocityArm(RosbridgeArmOptions(url=f"ws://127.0.0.1:{srv.port}", pose_topic="/ee_pose",
                                                   publish_rate_hz=200, command_timeout_s=5.0, pose_timeout_s=30.0,
                                                   max_malformed=3))
    assert wait_for(lambda: any(o.get("op") == "subscribe" for o in srv.ops))
    srv.publish("/ee_pose", GOOD_POSE)
    assert wait_for(lambda: arm.received >= 1)
    yield srv, arm
    arm.close()
    srv.close()


def publishes_with(srv, x):
    return [o for o in srv.publishes() if o["msg"]["twist"]["linear"]["x"] == x]


def test_pose_without_orientation_is_counted_and_publishing_goes_on(link):
    srv, arm = link
    srv.publish("/ee_pose", {"header": {}, "pose": {"position": {"x": 1.0, "y": 0.0, "z": 0.0}}})
    assert wait_for(lambda: arm.malformed == 1)
    assert "orientation" in arm.last_malformed
    assert arm._thread.is_alive()
    arm.command_twist([0.02, 0, 0, 0, 0, 0])
    assert wait_for(lambda: len(publishes_with(srv, 0.02)) >= 3)  # still publishing
    np.testing.assert_allclose(arm.pose()[:3, 3], [0.1, 0.2, 0.3])  # the last good pose


BAD = {
    "no orientation": json.dumps({"op": "publish", "topic": "/ee_pose", "msg": {"pose": {"position": {"x": 0, "y": 0, "z": 0}}}}),
    "NaN": '{"op": "publish", "topic": "/ee_pose", "msg": {"pose": {"position": {"x": NaN, "y": 0, "z": 0}, '
           '"orientation": {"w": 1, "x": 0, "y": 0, "z": 0}}}}',
    "Infinity": '{"op": "publish", "topic": "/ee_pose", "msg": {"pose": {"position": {"x": 0, "y": 0, "z": 0}, '
                '"orientation": {"w": Infinity, "x": 0, "y": 0, "z": 0}}}}',
    "1e999": '{"op": "publish", "topic": "/ee_pose", "msg": {"pose": {"position": {"x": 1e999, "y": 0, "z": 0}, '
             '"orientation": {"w": 1, "x": 0, "y": 0, "z": 0}}}}',
    "string number": json.dumps({"op": "publish", "topic": "/ee_pose", "msg": {"pose": {
        "position": {"x": "0.1", "y": 0, "z": 0}, "orientation": {"w": 1, "x": 0, "y": 0, "z": 0}}}}),
    "bool": json.dumps({"op": "publish", "topic": "/ee_pose", "msg": {"pose": {
        "position": {"x": True, "y": 0, "z": 0}, "orientation": {"w": 1, "x": 0, "y": 0, "z": 0}}}}),
    "null": json.dumps({"op": "publish", "topic": "/ee_pose", "msg": None}),
    "zero quaternion": json.dumps({"op": "publish", "topic": "/ee_pose", "msg": {"pose": {
        "position": {"x": 0, "y": 0, "z": 0}, "orientation": {"w": 0, "x": 0, "y": 0, "z": 0}}}}),
    "far away": json.dumps({"op": "publish", "topic": "/ee_pose", "msg": {"pose": {
        "position": {"x": 1e6, "y": 0, "z": 0}, "orientation": {"w": 1, "x": 0, "y": 0, "z": 0}}}}),
    "position a list": json.dumps({"op": "publish", "topic": "/ee_pose", "msg": {"pose": {
        "position": [0, 0, 0], "orientation": {"w": 1, "x": 0, "y": 0, "z": 0}}}}),
    "not JSON": "{op: publish",
    "an array": "[1, 2, 3]",
    "op not a string": json.dumps({"op": 3}),
    "deep nesting": "[" * 100000 + "]" * 100000,
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_every_malformed_message_is_counted_and_the_good_pose_kept(link, name):
    srv, arm = link
    srv.send_raw(BAD[name])
    assert wait_for(lambda: arm.malformed == 1), name
    assert arm._thread.is_alive() and arm.error is None
    np.testing.assert_allclose(arm.pose()[:3, 3], [0.1, 0.2, 0.3])
    arm.command_twist([0.03, 0, 0, 0, 0, 0])  # still accepted, still published
    assert wait_for(lambda: publishes_with(srv, 0.03))


def test_a_binary_frame_is_malformed(link):
    srv, arm = link
    for ws in list(srv.clients):
        ws.send(b"\x00\x01")
    assert wait_for(lambda: arm.malformed == 1) and "binary" in arm.last_malformed


def test_malformed_messages_in_a_row_are_a_fault(link):
    srv, arm = link
    for _ in range(3):
        srv.send_raw(BAD["no orientation"])
    assert wait_for(lambda: arm.error is not None)
    with pytest.raises(DeviceFault, match="malformed") as err:
        arm.command_twist(np.zeros(6))
    assert err.value.kind == "connection"


def test_a_dead_thread_is_a_fault_at_the_next_command_and_read(link, monkeypatch):
    srv, arm = link

    def boom(raw):
        raise RuntimeError("bug in a handler")

    monkeypatch.setattr(arm, "on_message", boom)
    srv.publish("/ee_pose", GOOD_POSE)
    assert wait_for(lambda: not arm._thread.is_alive())
    with pytest.raises(DeviceFault, match="thread died") as err:
        arm.command_twist(np.zeros(6))
    assert err.value.kind == "connection"
    with pytest.raises(DeviceFault):
        arm.pose()


def test_a_closed_websocket_is_a_fault_at_the_next_command(link):
    srv, arm = link
    srv.drop_clients()
    assert wait_for(lambda: arm.error is not None)
    with pytest.raises(DeviceFault) as err:
        arm.command_twist(np.zeros(6))
    assert err.value.kind == "connection"


def test_no_pose_for_the_timeout_is_a_stale_fault():
    srv = RosbridgeServer()
    arm = RosbridgeVelocityArm(RosbridgeArmOptions(url=f"ws://127.0.0.1:{srv.port}", pose_topic="/ee_pose",
                                                   pose_timeout_s=0.05))
    try:
        with pytest.raises(DeviceFault) as err:
            arm.pose()  # nothing is ever published on /ee_pose
        assert err.value.kind == "stale"
    finally:
        arm.close()
        srv.close()


@pytest.mark.parametrize("twist", [np.zeros((2, 3)), [0.0] * 5, [np.nan, 0, 0, 0, 0, 0], [np.inf] + [0.0] * 5, "abc"])
def test_a_twist_is_six_finite_numbers(link, twist):
    _, arm = link
    with pytest.raises(DeviceFault) as err:
        arm.command_twist(twist)
    assert err.value.kind == "command"


def test_close_unsubscribes_and_unadvertises_with_the_spec_fields():
    srv = RosbridgeServer()
    arm = RosbridgeVelocityArm(RosbridgeArmOptions(url=f"ws://127.0.0.1:{srv.port}", pose_topic="/ee_pose"))
    try:
        assert wait_for(lambda: len(srv.ops) >= 2)
        assert srv.ops[1] == {"op": "subscribe", "topic": "/ee_pose", "type": "geometry_msgs/PoseStamped"}
    finally:
        arm.close()
    assert wait_for(lambda: any(o["op"] == "unadvertise" for o in srv.ops))
    tail = [o for o in srv.ops if o["op"] in ("unsubscribe", "unadvertise")]
    assert tail == [{"op": "unsubscribe", "topic": "/ee_pose"},
                    {"op": "unadvertise", "topic": "/servo_node/delta_twist_cmds"}]
    srv.close()


# -- options: schemes and forms, not hosts ----------------------------------------------------
@pytest.mark.parametrize("url", ["ws://localhost:9090", "wss://robot-pc.lab.example:443/rosbridge", "ws://10.0.0.5"])
def test_websocket_urls_are_accepted(url):
    assert check_ws_url(url) == url


@pytest.mark.parametrize("url", ["http://robot:9090", "file:///etc/passwd", "ws://", "ws://a:99999", "ws://u:p@h:1",
                                 "ws://h:0", "ws://h:1/x y", "robot:9090", "ws://h:9090#x", ""])
def test_other_urls_are_refused(url):
    with pytest.raises(ValueError):
        check_ws_url(url)


@pytest.mark.parametrize("host", ["192.168.1.1", "netft", "netft-1.lab.example"])
def test_hosts_are_accepted(host):
    assert check_host(host) == host


@pytest.mark.parametrize("host", ["http://192.168.1.1", "192.168.1.1:80", "a b", "x/y", "1.2.3", "", "-bad", "h_st"])
def test_other_host_forms_are_refused(host):
    with pytest.raises(ValueError):
        check_host(host)


RIG_PROTOCOL = """format: 1
name: links
rig:
  name: r
  backend: real
  devices:
    arm:
      plugin: velocity_arm
      options: {{real: {{url: "{url}"}}}}
    ft:
      plugin: ati_netft
      options: {{real: {{host: "{host}"}}}}
method:
  plugin: cooperative_transport
variables:
  task: {{levels: [x]}}
  controller: {{levels: [sp]}}
phases:
  - name: p
    cross: [task, controller]
"""


def test_validate_locates_a_bad_url_and_host(tmp_path, capsys):
    p = tmp_path / "p.yaml"
    p.write_text(RIG_PROTOCOL.format(url="http://robot:9090", host="http://netft/x"))
    with pytest.raises(SystemExit) as exc:
        main(["validate", str(p)])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "Traceback" not in err
    assert "rig.devices.arm.options.real.url" in err and "ws:// or wss://" in err
    assert "rig.devices.ft.options.real.host" in err


# -- Net F/T: the rig rests between trials --------------------------------------------------
def test_tare_after_the_rest_restarts_the_stream():
    """safe_state (between trials) stops the RDT stream; the next trial's tare must start it again.

    Before, the tare took the last record of the previous trial and every read
    of the second trial was stale.
    """
    sim = RdtSimulator([1000000, 0, 0, 0, 0, 0], max_records=None, rate_hz=1000)
    ft = NetFTReal(NetFTRealOptions(host="127.0.0.1", port=sim.port, stale_timeout_s=0.05))
    try:
        assert wait_for(lambda: ft.received > 5)
        ft.read()
        ft.safe_state()
        assert wait_for(lambda: not sim.streaming)

        def stale():
            try:
                ft.read()
                return False
            except DeviceFault:
                return True

        assert wait_for(stale)
        sim.counts = [2000000, 0, 0, 0, 0, 0]
        ft.tare()
        assert sim.streaming
        w, _ = ft.read()  # fresh records of the new stream (which numbers its records from 1 again)
        np.testing.assert_allclose(w, np.zeros(6), atol=1e-12)
        np.testing.assert_allclose(ft.offset[:3], [2.0, 0, 0])
    finally:
        ft.close()
        sim.close()


# -- any message: a pose or MalformedMessage, nothing else ------------------------------------
def _json_values():
    from hypothesis import strategies as st

    scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30),
                        st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=4))
    return st.recursive(scalars, lambda inner: st.one_of(
        st.lists(inner, max_size=3),
        st.dictionaries(st.sampled_from(["pose", "position", "orientation", "x", "y", "z", "w", "header"]), inner,
                        max_size=5)), max_leaves=20)


def _near_poses():
    """Mostly well-formed poses with one field spoilt: the cases a random tree rarely reaches."""
    from hypothesis import strategies as st

    num = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**20, 10**20), st.booleans(),
                    st.text(max_size=3), st.none())
    return st.fixed_dictionaries({"pose": st.fixed_dictionaries({
        "position": st.fixed_dictionaries({"x": num, "y": num, "z": num}),
        "orientation": st.fixed_dictionaries({"w": num, "x": num, "y": num, "z": num})})})


def test_pose_parser_returns_a_rigid_pose_or_malformed():
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    from softlab_plugins.rosbridge import MalformedMessage, pose_from_message

    @settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(st.one_of(_json_values(), _near_poses()))
    def check(msg):
        try:
            T = pose_from_message(msg)
        except MalformedMessage:
            return
        assert T.shape == (4, 4) and np.isfinite(T).all()
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)
        assert np.abs(T[:3, 3]).max() <= 100.0

    check()

"""ch. 4 devices: Net F/T RDT over loopback UDP, MoveIt Servo over a loopback rosbridge, and the sim backends.

The loopback simulators (the rehearsal servers of ``rehearsal.py``) speak the
real bytes: RDT requests ``!HHI`` and records ``!3I6i`` (ATI Net F/T manual,
facts.md), rosbridge v2 JSON ops; test_rehearsal.py pins them by hand.
No assertion depends on timing: waits poll for a condition with a generous cap.
"""

from __future__ import annotations

import http.server
import socket
import struct
import threading
import time

import numpy as np
import pytest

from softlab.errors import DeviceFault
from softlab_plugins.arms.velocity_arm import RosbridgeArmOptions, RosbridgeVelocityArm, VelocityArm
from softlab_plugins.rosbridge import pose_from_message, twist_message
from softlab_plugins.sensors.netft import (
    NetFT,
    NetFTReal,
    NetFTRealOptions,
    SimFTOptions,
    SimNetFT,
    fetch_counts,
    seq_diff,
    shift_wrench,
)
from softlab_plugins.methods.cooperative_grasp.rehearsal import RdtSimulator, RosbridgeServer
from softlab_plugins.methods.cooperative_grasp.world import CooperativeTransportWorld, WorldOptions

from .loopback import wait_for


def test_seq_diff_is_signed_and_wraps():
    """Signed 32-bit difference: 0xFFFFFFFF -> 1 is +2, 7 -> 5 is -2."""
    assert seq_diff(1, 0xFFFFFFFF) == 2
    assert seq_diff(5, 7) == -2
    assert seq_diff(10, 10) == 0


def test_rdt_stream_over_loopback_counts_scale_loss_and_stop():
    counts = [1000000, -2000000, 3500000, 100000, -50000, 25000]  # 1 N, -2 N, 3.5 N; 0.1, -0.05, 0.025 N·m
    sim = RdtSimulator(counts, skip={5, 6, 9})
    ft = NetFTReal(NetFTRealOptions(host="127.0.0.1", port=sim.port, counts_per_force=1e6, counts_per_torque=1e6,
                                    stale_timeout_s=1.0))
    try:
        assert wait_for(lambda: ft.received >= 50)
        # the start request is the real 8 bytes: 0x1234, command 2, count 0
        assert sim.requests[0] == bytes.fromhex("12340002") + b"\x00\x00\x00\x00"
        w, stamp = ft.read()
        np.testing.assert_allclose(w, [1.0, -2.0, 3.5, 0.1, -0.05, 0.025])
        assert wait_for(lambda: sim.sent >= 200)
        assert wait_for(lambda: ft.received + ft.lost >= 200 + 3 - 0)
        assert ft.lost == 3
        ft.tare()
        w, _ = ft.read()
        np.testing.assert_allclose(w, np.zeros(6), atol=1e-12)
        ft.safe_state()
        assert wait_for(lambda: sim.requests[-1] == struct.pack("!HHI", 0x1234, 0, 0))
    finally:
        ft.close()
        sim.close()


def test_rdt_silence_is_a_stale_fault():
    sim = RdtSimulator([0] * 6)
    sim.pause.set()
    ft = NetFTReal(NetFTRealOptions(host="127.0.0.1", port=sim.port, stale_timeout_s=0.02))
    try:
        with pytest.raises(DeviceFault) as err:
            ft.read()
        assert err.value.kind == "stale"
    finally:
        ft.close()
        sim.close()


def test_calibration_is_read_from_netftapi2_xml():
    """cfgcpf / cfgcpt from a loopback http://host/netftapi2.xml."""
    body = b"<netft><cfgcpf>1000000</cfgcpf><cfgcpt>1000</cfgcpt></netft>"

    class H(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            if self.path != "/netftapi2.xml":
                self.send_error(404)
                return
            self.send_response(200)
            self.send_header("Content-Type", "text/xml")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *a):
            pass

    srv = http.server.HTTPServer(("127.0.0.1", 0), H)
    th = threading.Thread(target=srv.serve_forever, daemon=True)
    th.start()
    try:
        assert fetch_counts("127.0.0.1", srv.server_address[1]) == (1e6, 1e3)
    finally:
        srv.shutdown()
        srv.server_close()
    with pytest.raises(DeviceFault):
        fetch_counts("127.0.0.1", srv.server_address[1], timeout=0.5)


def test_wrench_moves_from_sensor_to_patch_centre():
    """m_C = m_S - r × f with r = (0, 0, d): a 2 N force along x adds -2 d about y."""
    w = np.array([2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    out = shift_wrench(w, 0.02)
    np.testing.assert_allclose(out, [2.0, 0, 0, 0, -0.04, 0])


def test_rosbridge_arm_advertises_republishes_and_stops():
    srv = RosbridgeServer()
    arm = RosbridgeVelocityArm(RosbridgeArmOptions(url=f"ws://127.0.0.1:{srv.port}", pose_topic="/ee_pose",
                                                   publish_rate_hz=200, command_timeout_s=5.0))
    try:
        assert wait_for(lambda: any(o.get("op") == "subscribe" for o in srv.ops))
        adv = [o for o in srv.ops if o["op"] == "advertise"][0]
        assert adv == {"op": "advertise", "topic": "/servo_node/delta_twist_cmds", "type": "geometry_msgs/TwistStamped"}
        arm.command_twist([0.01, -0.02, 0.03, 0.1, 0.0, -0.2])
        # the same command is republished continuously
        def same_count():
            return sum(1 for o in srv.publishes() if o["msg"]["twist"]["linear"]["x"] == 0.01)
        assert wait_for(lambda: same_count() >= 5)
        msg = [o for o in srv.publishes() if o["msg"]["twist"]["linear"]["x"] == 0.01][-1]
        assert msg["topic"] == "/servo_node/delta_twist_cmds"
        assert msg["msg"]["twist"] == {"linear": {"x": 0.01, "y": -0.02, "z": 0.03},
                                       "angular": {"x": 0.1, "y": 0.0, "z": -0.2}}
        assert msg["msg"]["header"]["frame_id"] == "base"
        # pose from the subscribed topic
        srv.publish("/ee_pose", {"header": {}, "pose": {"position": {"x": 0.1, "y": 0.2, "z": 0.3},
                                                        "orientation": {"w": 0.0, "x": 0.0, "y": 0.0, "z": 1.0}}})
        assert wait_for(lambda: arm.pose()[0, 3] == 0.1)
        np.testing.assert_allclose(arm.pose()[:3, :3], np.diag([-1.0, -1.0, 1.0]), atol=1e-12)
        arm.safe_state()
        n = len(srv.publishes())
        assert wait_for(lambda: len(srv.publishes()) >= n + 3)
        assert all(v == 0.0 for v in srv.publishes()[-1]["msg"]["twist"]["linear"].values())
    finally:
        arm.close()
        srv.close()


def test_rosbridge_dead_mans_switch_zeroes_an_old_command():
    srv = RosbridgeServer()
    arm = RosbridgeVelocityArm(RosbridgeArmOptions(url=f"ws://127.0.0.1:{srv.port}", publish_rate_hz=200,
                                                   command_timeout_s=0.02))
    try:
        arm.command_twist([0.05, 0, 0, 0, 0, 0])
        # no new command: once it is older than 20 ms, zero twists are published
        assert wait_for(lambda: srv.publishes() and srv.publishes()[-1]["msg"]["twist"]["linear"]["x"] == 0.0
                        and any(o["msg"]["twist"]["linear"]["x"] == 0.05 for o in srv.publishes()))
    finally:
        arm.close()
        srv.close()


def test_rosbridge_unreachable_is_a_device_fault():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    with pytest.raises(DeviceFault) as err:
        RosbridgeVelocityArm(RosbridgeArmOptions(url=f"ws://127.0.0.1:{port}", connect_timeout_s=0.5))
    assert err.value.kind == "connection"


def test_message_helpers_roundtrip():
    m = twist_message([1, 2, 3, 4, 5, 6], "base", 12.5)
    assert m["header"]["stamp"] == {"secs": 12, "nsecs": 500000000}
    T = pose_from_message({"position": {"x": 1, "y": 2, "z": 3}, "orientation": {"w": 1, "x": 0, "y": 0, "z": 0}})
    np.testing.assert_allclose(T, [[1, 0, 0, 1], [0, 1, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]])


def test_sim_devices_read_the_world():
    world = CooperativeTransportWorld(WorldOptions(), seed=0)
    arm = VelocityArm.build(VelocityArm.Options(), "sim", world, "arm")
    ft = NetFT.build(NetFT.Options(sim={"noise_force": 0.0, "noise_torque": 0.0}), "sim", world, "ft")
    w, t = ft.read()
    np.testing.assert_allclose(w, SimFTOptions().bias)  # untared: the bias
    ft.tare()
    np.testing.assert_allclose(ft.read()[0], np.zeros(6), atol=1e-12)  # N, N·m: wrench minus tare, rounded
    arm.command_twist([0, 0, 0.1, 0, 0, 0])
    for _ in range(200):
        world.step(1e-3)
    assert arm.pose()[2, 3] > world.sim.x_p[2] - 1e-12 and arm.pose()[2, 3] > -0.004
    assert ft.read()[1] == pytest.approx(0.2)
    arm.safe_state()
    assert world.sim._cmd == (0.0,) * 6


def test_sim_ft_noise_and_stall():
    world = CooperativeTransportWorld(WorldOptions(), seed=0)
    ft = SimNetFT(world.sim, SimFTOptions(noise_force=0.1, noise_torque=0.01, stall_at_s=0.01), seed=1)
    ft.tare()
    samples = []
    for _ in range(8):
        samples.append(ft.read()[0])
        world.step(1e-3)
    for _ in range(5):
        world.step(1e-3)  # past the stall time
    frozen = []
    for _ in range(3):
        frozen.append(ft.read())
        world.step(1e-3)
    assert frozen[0][1] == frozen[1][1] == frozen[2][1]
    np.testing.assert_array_equal(frozen[0][0], frozen[2][0])
    assert np.std(np.array(samples)[:, :3]) > 0.02  # the noise is there


def test_sim_backend_needs_the_world():
    from softlab.errors import SoftlabError

    with pytest.raises(SoftlabError, match="cooperative_transport_world"):
        NetFT.build(NetFT.Options(), "sim", None, "ft")


def test_method_on_the_real_backends_over_loopback():
    """The method with the real devices: RDT over UDP in, MoveIt Servo twists over rosbridge out, wall clock.

    The loopback Net F/T reports (as counts on the wire) the box pressing 8 N
    on the plate, inside [f_min, f_max] = [5, 25] N so e_n = 0, and dragging it
    6 N along +x, beyond the cone μ_s f_n = 0.7·0.8·8 = 4.48 N: Alg. 1 asks the
    robot to follow along +x at k_f (6 − 4.48) = 0.076 m/s, and rosbridge must
    carry that twist. Then the F/T falls silent; the same cycle that finds it
    stale commands a zero twist, which rosbridge carries too, and the trial is
    marked.
    """
    from softlab.api import ParticipantState, TrialSpec
    from softlab.hardware.clock import WallClock
    from softlab.hardware.loops import RealtimeLoop
    from softlab.testing import FakeTrialContext
    from softlab_plugins.methods.cooperative_grasp.method import CooperativeTransport

    # the load on the plate: pressing 8 N (the plate pushed along -z), dragged 6 N along +x
    sim = RdtSimulator([6000000, 0, -8000000, 0, 0, 0])
    sim.sent = -10**9  # stream until paused
    srv = RosbridgeServer()
    arm = RosbridgeVelocityArm(RosbridgeArmOptions(url=f"ws://127.0.0.1:{srv.port}", publish_rate_hz=200,
                                                   command_timeout_s=1.0))
    ft = NetFTReal(NetFTRealOptions(host="127.0.0.1", port=sim.port, stale_timeout_s=0.05))

    class WallContext(FakeTrialContext):
        def control_loop(self, step, rate_hz, duration=None, max_ticks=None, on_fault=None):
            return RealtimeLoop(WallClock(), miss_limit=10**6).run(step, rate_hz, duration=duration,
                                                                    max_ticks=max_ticks, on_fault=on_fault)

    try:
        assert wait_for(lambda: ft.received > 5)
        method = CooperativeTransport(CooperativeTransport.Options(rate_hz=200, controller={"rate_hz": 200},
                                                                   timeout_s=30.0))
        trial = TrialSpec(index=0, phase="test", participant="P01", levels={"controller": "ep"}, codes={}, seed=1)
        ctx = WallContext(trial=trial, devices={"arm": arm, "ft": ft}, world=None,
                          participant=ParticipantState("P01", "human", 1, {}))
        # the method tares at the start; here the box is already pressed, so keep the true load
        orig_tare = ft.tare

        def tare():
            orig_tare()
            ft.offset = np.zeros(6)

        ft.tare = tare
        orig_read, reads = ft.read, [0]

        def read():
            reads[0] += 1
            if reads[0] == 100:  # the sensor falls silent after 100 cycles (0.5 s at 200 Hz)
                sim.pause.set()
            return orig_read()

        ft.read = read
        res = method.run_trial(ctx)
        assert res.outcome == "fault: stale" and res.success is False
        assert res.metrics["fault_latency_cycles"] == 0.0
        assert "contact" in ctx.states  # 8 N of pressing was seen as contact
        pubs = srv.publishes()
        assert pubs, "twists were published over rosbridge"
        lin = [p["msg"]["twist"]["linear"] for p in pubs]
        k_f = method.options.controller.k_f
        expected = k_f * (6.0 - 0.7 * 0.8 * 8.0)
        vx = max(v["x"] for v in lin)
        assert vx == pytest.approx(expected, rel=0.1)  # following the drag, along +x
        assert max(abs(v["z"]) + abs(v["y"]) for v in lin) < 0.1 * expected  # nothing else
        assert wait_for(lambda: srv.publishes()[-1]["msg"]["twist"]["linear"]["x"] == 0.0)
    finally:
        arm.close()
        ft.close()
        srv.close()
        sim.close()

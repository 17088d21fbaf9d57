"""What the simulation knows, as devices: motion capture of the box, the virtual operator, the patch's corners.

The ch. 4 method reads these roles through ``ctx.devices`` and never the world;
the real mocap backend is tested against a loopback rosbridge server speaking
the same bytes, with NaN, inf and out-of-range poses refused at the boundary.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from softlab.api import EmergencyStop, ParticipantState, TrialSpec
from softlab.errors import DeviceFault, SoftlabError
from softlab.hardware.limits import guard_device
from softlab.testing import FakeTrialContext
from softlab_plugins.methods.cooperative_grasp.devices import PatchContact, VirtualOperator, sim_devices
from softlab_plugins.methods.cooperative_grasp.method import CooperativeTransport
from softlab_plugins.methods.cooperative_grasp.rehearsal import RosbridgeServer
from softlab_plugins.methods.cooperative_grasp.world import CooperativeTransportWorld, WorldOptions
from softlab_plugins.sensors.mocap import MocapPose, RosbridgeMocap, RosbridgeMocapOptions

from .loopback import wait_for

TRIAL = TrialSpec(index=0, phase="test", participant="P01", levels={"controller": "ep"}, codes={}, seed=5)
PART = ParticipantState(id="P01", kind="virtual", seed=5, model={"skill": "skilled"})


def pose_msg(x=0.1, y=0.2, z=0.3, q=(1.0, 0.0, 0.0, 0.0)):
    w, qx, qy, qz = q
    return {"header": {}, "pose": {"position": {"x": x, "y": y, "z": z},
                                   "orientation": {"w": w, "x": qx, "y": qy, "z": qz}}}


# -- sim backends ----------------------------------------------------------------------------
def test_sim_mocap_reports_the_worlds_box_exactly():
    world = CooperativeTransportWorld(WorldOptions(), seed=0)
    box = MocapPose.build(MocapPose.Options(), "sim", world, "box")
    world.sim.command_twist([0.0, 0.0, 0.05, 0.0, 0.0, 0.0])
    for _ in range(300):
        world.step(1e-3)
    T = box.pose()
    assert tuple(T[:3, 3].tolist()) == world.sim._xb  # the same floats, not a copy through arithmetic
    assert tuple(T[:3, :3].reshape(9).tolist()) == world.sim._Rb
    assert T[3].tolist() == [0.0, 0.0, 0.0, 1.0]


def test_sim_mocap_refuses_an_untracked_body_and_a_world_without_bodies():
    world = CooperativeTransportWorld(WorldOptions(), seed=0)
    with pytest.raises(SoftlabError, match="tracks no body 'boxx'") as err:
        MocapPose.build({"body": "boxx"}, "sim", world, "box")
    assert "box" in (err.value.hint or "")
    with pytest.raises(SoftlabError, match="needs a world that tracks bodies"):
        MocapPose.build({}, "sim", None, "box")


def test_the_operator_is_told_the_task_and_reports_its_progress():
    world = CooperativeTransportWorld(WorldOptions(), seed=0)
    op = VirtualOperator.build(None, "sim", world, "operator")
    with pytest.raises(SoftlabError, match="not reset for a trial"):
        op.assign((0.1, 0.0, 0.0), (0.0, 1.0, 0.0), 0.0)
    world.reset(TRIAL, PART)
    op.assign((0.1, 0.0, 0.0), (0.0, 1.0, 0.0), 20.0)
    assert world.operator is not None and world.task.displacement == (0.1, 0.0, 0.0)
    assert op.started() is None and not op.path_done() and not op.placed()
    (gx, gy, gz), G = op.goal()
    assert (gx, gy, gz) == pytest.approx((0.1, 0.0, world.options.box.size[2] / 2))
    assert math.degrees(math.acos((G[0] + G[4] + G[8] - 1) / 2)) == pytest.approx(20.0)
    assert "speed" in op.params()
    # a new trial's reset drops the operator: asking for its goal before the next assign is an error
    world.reset(TRIAL, PART)
    with pytest.raises(SoftlabError, match="assign"):
        op.goal()


@pytest.mark.parametrize("cls", [VirtualOperator, PatchContact])
def test_on_a_real_rig_the_sim_only_devices_say_they_do_not_exist_and_the_method_leaves_them_out(cls):
    dev = guard_device(cls.build(None, "real", None, "x"), "x", None, None)
    assert dev.absent is True and "does not exist on a real rig" in dev.why
    world = CooperativeTransportWorld(WorldOptions(), seed=0)
    devices = sim_devices(world, observers=False)
    devices["operator" if cls is VirtualOperator else "contact"] = dev
    ctx = FakeTrialContext(trial=TRIAL, devices=devices, world=world, participant=PART)
    world.reset(TRIAL, PART)
    res = CooperativeTransport(CooperativeTransport.Options(timeout_s=0.5)).run_trial(ctx)
    assert res.outcome == "timeout" and "operator" not in res.data  # nobody to ask: the real-rig logic ran


def test_the_patch_corners_follow_the_contact():
    world = CooperativeTransportWorld(WorldOptions(gravity=0.0), seed=0)
    contact = PatchContact.build(None, "sim", world, "contact")
    world.sim._contact()
    assert contact.corners() == 0.0  # the plate starts a gap away
    world.sim.reset(plate_gap=-0.0005)  # pressed flat on the box
    world.sim._contact()
    assert contact.corners() == 4.0


def test_the_guards_pass_the_declared_queries_and_refuse_assign_after_the_latch():
    """Deny-by-default guards: the devices declare what they offer; assign is a command, refused once latched."""
    world = CooperativeTransportWorld(WorldOptions(), seed=0)
    world.reset(TRIAL, PART)
    op = guard_device(VirtualOperator.build(None, "sim", world, "operator"), "operator", None, None)
    op.assign((0.1, 0.0, 0.0), (0.0, 1.0, 0.0), 0.0)
    assert op.started() is None and op.goal()[0][0] == pytest.approx(0.1)
    with pytest.raises(DeviceFault, match="non-finite") as err:
        op.assign((math.nan, 0.0, 0.0), (0.0, 1.0, 0.0), 0.0)
    assert err.value.kind == "limit"
    op._guard.latch()
    with pytest.raises(EmergencyStop):
        op.assign((0.1, 0.0, 0.0), (0.0, 1.0, 0.0), 0.0)
    assert op.placed() is False  # queries still answer
    contact = guard_device(PatchContact.build(None, "sim", world, "contact"), "contact", None, None)
    assert contact.corners() == 0.0
    box = guard_device(MocapPose.build({}, "sim", world, "box"), "box", None, None)
    assert box.pose().shape == (4, 4)


# -- the method reads devices, never the world ---------------------------------------------
class NoWorld:
    """A ctx.world that fails the test on any use."""

    def __getattr__(self, name):
        raise AssertionError(f"the method read ctx.world.{name}")


def test_the_method_never_reads_the_world():
    world = CooperativeTransportWorld(WorldOptions(), seed=0)
    method = CooperativeTransport(CooperativeTransport.Options(
        tasks={"short": {"displacement": [0.1, 0.0, 0.0]}}, task="short"))
    ctx = FakeTrialContext(trial=TRIAL, devices=sim_devices(world), world=world, participant=PART)
    ctx.world = NoWorld()  # the clock steps the world; the method must not reach it
    world.reset(TRIAL, PART)
    res = method.run_trial(ctx)
    assert res.outcome == "placed" and res.metrics["placement_error"] < 0.03
    assert ctx.states == ["approach", "contact", "transport", "place"]
    assert res.data["operator"]["speed"] > 0


def test_without_the_optional_roles_the_box_stream_is_not_recorded():
    """A rig with arm and F/T only (a real rig without mocap): no box stream, and no operator to ask."""
    world = CooperativeTransportWorld(WorldOptions(), seed=0)
    method = CooperativeTransport(CooperativeTransport.Options(timeout_s=1.0))
    ctx = FakeTrialContext(trial=TRIAL, devices=sim_devices(world, observers=False), world=world, participant=PART)
    world.reset(TRIAL, PART)
    res = method.run_trial(ctx)
    assert world.operator is None  # nobody told the world's operator a task
    assert res.outcome == "timeout" and "box" not in ctx.recorded and "operator" not in res.data


def test_a_role_with_the_wrong_device_is_a_clear_error():
    world = CooperativeTransportWorld(WorldOptions(), seed=0)
    devices = sim_devices(world)
    devices["box"] = devices["contact"]  # no pose()
    method = CooperativeTransport(CooperativeTransport.Options())
    ctx = FakeTrialContext(trial=TRIAL, devices=devices, world=world, participant=PART)
    world.reset(TRIAL, PART)
    with pytest.raises(SoftlabError, match="role 'box' is not a pose sensor"):
        method.run_trial(ctx)


def test_a_mocap_fault_mid_trial_commands_zero_and_marks_the_trial():
    world = CooperativeTransportWorld(WorldOptions(), seed=0)
    devices = sim_devices(world)
    inner, calls = devices["box"], [0]

    class Flaky:
        def pose(self):
            calls[0] += 1
            if calls[0] == 30:
                raise DeviceFault("motion capture lost the box", device="box", kind="stale")
            return inner.pose()

        def safe_state(self):
            pass

        def close(self):
            pass

    devices["box"] = Flaky()
    method = CooperativeTransport(CooperativeTransport.Options())
    ctx = FakeTrialContext(trial=TRIAL, devices=devices, world=world, participant=PART)
    world.reset(TRIAL, PART)
    res = method.run_trial(ctx)
    assert res.outcome == "fault: stale" and res.metrics["faults"] == 1.0
    assert world.sim._cmd == (0.0,) * 6
    (ev,) = [e for e in ctx.events if e["kind"] == "fault"]
    assert ev["data"]["device"] == "box" and ev["data"]["cycle"] == 29 * 10  # the 30th recorded row


# -- the real mocap backend over loopback ------------------------------------------------------
@pytest.fixture
def mocap():
    srv = RosbridgeServer()
    dev = RosbridgeMocap(RosbridgeMocapOptions(url=f"ws://127.0.0.1:{srv.port}", topic="/mocap/box/pose",
                                               stale_timeout_s=0.3), role="box")
    try:
        assert wait_for(lambda: any(o.get("op") == "subscribe" for o in srv.ops))
        yield srv, dev
    finally:
        dev.close()
        srv.close()


def test_real_mocap_subscribes_and_reports_the_latest_pose(mocap):
    srv, dev = mocap
    sub = [o for o in srv.ops if o["op"] == "subscribe"][0]
    assert sub == {"op": "subscribe", "topic": "/mocap/box/pose", "type": "geometry_msgs/PoseStamped"}
    with pytest.raises(DeviceFault, match="since connecting") as err:
        dev.pose()
    assert err.value.kind == "stale"
    srv.publish("/other", pose_msg(x=9.0))  # another topic: not the box
    srv.publish("/mocap/box/pose", pose_msg(x=0.25, q=(0.0, 0.0, 0.0, 1.0)))
    assert wait_for(lambda: dev.received >= 2 and dev._pose is not None)
    T = dev.pose()
    assert T[0, 3] == 0.25 and T[1, 3] == 0.2
    np.testing.assert_allclose(T[:3, :3], np.diag([-1.0, -1.0, 1.0]), atol=1e-12)


@pytest.mark.parametrize("raw, why", [
    (json.dumps({"op": "publish", "topic": "/mocap/box/pose", "msg": pose_msg(x=math.nan)}), "not finite"),
    ('{"op": "publish", "topic": "/mocap/box/pose", "msg": {"pose": {"position": {"x": 1e999, "y": 0, "z": 0}, '
     '"orientation": {"w": 1, "x": 0, "y": 0, "z": 0}}}}', "not finite"),
    (json.dumps({"op": "publish", "topic": "/mocap/box/pose", "msg": pose_msg(z=250.0)}), "100 m"),
    (json.dumps({"op": "publish", "topic": "/mocap/box/pose", "msg": pose_msg(q=(0.0, 0.0, 0.0, 0.0))}),
     "unit quaternion"),
    (json.dumps({"op": "publish", "topic": "/mocap/box/pose", "msg": {"pose": {"position": {"x": 0}}}}), "no orientation"),
])
def test_real_mocap_refuses_a_bad_pose_as_a_reading_fault_until_a_good_one_comes(mocap, raw, why):
    srv, dev = mocap
    srv.publish("/mocap/box/pose", pose_msg())
    assert wait_for(lambda: dev._pose is not None)
    srv.send_raw(raw)
    assert wait_for(lambda: dev.malformed == 1)
    with pytest.raises(DeviceFault, match=why) as err:
        dev.pose()
    assert err.value.kind == "reading" and err.value.device == "box"
    srv.publish("/mocap/box/pose", pose_msg(x=0.4))
    assert wait_for(lambda: dev._bad is None)
    assert dev.pose()[0, 3] == 0.4


def test_real_mocap_goes_stale_and_a_dropped_link_is_a_connection_fault(mocap):
    srv, dev = mocap
    srv.publish("/mocap/box/pose", pose_msg())
    assert wait_for(lambda: dev._pose is not None)
    assert wait_for(lambda: _raises(dev.pose) == "stale", cap=2.0)
    srv.drop_clients()
    assert wait_for(lambda: _raises(dev.pose) == "connection", cap=3.0)


def _raises(fn):
    try:
        fn()
    except DeviceFault as exc:
        return exc.kind
    return None


def test_real_mocap_unreachable_is_a_connection_fault():
    from tests.cli.test_doctor import closed_port

    with pytest.raises(DeviceFault, match="cannot reach rosbridge") as err:
        RosbridgeMocap(RosbridgeMocapOptions(url=f"ws://127.0.0.1:{closed_port()}", connect_timeout_s=0.5))
    assert err.value.kind == "connection"


def test_mocap_options_refuse_a_bad_url_or_topic():
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="ws:// or wss://"):
        RosbridgeMocapOptions(url="http://robot:9090")
    with pytest.raises(ValidationError, match="not a ROS name"):
        RosbridgeMocapOptions(topic="mocap box")
    assert MocapPose.endpoints({"real": {"url": "ws://10.0.0.5:9091"}})[0][1:3] == ("10.0.0.5", 9091)


def test_a_misnamed_mocap_body_is_a_configuration_error_located_at_its_device(tmp_path):
    """A configuration error found when the rig is built: a SoftlabError naming the rig file and the device's key,
    not a DeviceFault (nothing happened to a device)."""
    from tests.ch4 import reference as ref

    rig = (ref.ROOT / "devices" / "rigs" / "ch4_sawyer_ft.yaml").read_text().replace("body: box ", "body: lid ")
    assert "body: lid" in rig
    (tmp_path / "rig.yaml").write_text(rig)
    proto = ref.protocol_file(tmp_path, "p", "ch4_characterization.yaml", {"phases.0.repetitions": 1})
    proto.write_text(proto.read_text().replace(str(ref.ROOT / "devices" / "rigs" / "ch4_sawyer_ft.yaml"),
                                               str(tmp_path / "rig.yaml")))
    from softlab.engine.runner import run_protocol

    with pytest.raises(SoftlabError) as err:
        run_protocol(proto, store=tmp_path / "s.sqlite")
    assert not isinstance(err.value, DeviceFault)
    (problem,) = err.value.problems
    assert problem.where.file == str(tmp_path / "rig.yaml") and problem.where.key_path == "devices.box"
    assert "tracks no body 'lid'" in problem.message


def test_without_an_operator_the_goal_is_the_first_box_pose_moved_by_the_task():
    """A real rig with motion capture but no virtual operator: the placement errors are measured from the box's
    first pose displaced and turned by the task (here the box stays put, so the error is the task itself)."""
    world = CooperativeTransportWorld(WorldOptions(), seed=0)
    devices = sim_devices(world)
    del devices["operator"]
    method = CooperativeTransport(CooperativeTransport.Options(
        tasks={"turn": {"displacement": [0.3, 0.0, 0.4], "rotation_deg": 30.0}}, task="turn", timeout_s=0.2))
    ctx = FakeTrialContext(trial=TRIAL, devices=devices, world=world, participant=PART)
    world.reset(TRIAL, PART)
    res = method.run_trial(ctx)
    assert res.outcome == "timeout"
    box = ctx.recorded["box"][0][1]
    assert box["err_pos"][0] == pytest.approx(0.5, abs=1e-3)  # |(0.3, 0, 0.4)|, the box not yet moved
    assert math.degrees(box["err_ang"][0]) == pytest.approx(30.0, abs=0.01)
    assert box["corners"][0] == 0.0  # the plate starts a gap away

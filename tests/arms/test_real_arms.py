"""The real backends of the sawyer (Intera joint commands) and lbr_iiwa (MoveIt) over a loopback rosbridge.

Waits poll for a condition with a generous cap (tests/ch4/loopback.wait_for);
nothing is timed. Moves are a few centimetres at 0.1 m/s so that a run takes
well under a second of wall time per move.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from softlab.errors import DeviceFault
from softlab_plugins.arms.lbr_iiwa import LbrIiwa, retime
from softlab_plugins.arms.sawyer import Sawyer
from tests.ch4.loopback import wait_for

from .robots import LoopbackMoveIt, LoopbackSawyer

DOWN = np.array([0.0, 0.0, 1.0, 0.0])


def real(plugin, port, **real_opts):
    opts = {"base_pos": (-0.6, 0.0, 0.0), "max_speed": 0.1,
            "real": {"url": f"ws://127.0.0.1:{port}", "joint_timeout_s": 2.0, **real_opts}}
    return plugin.build(plugin.options_from(opts), "real", None, "arm")


@pytest.fixture
def sawyer():
    srv = LoopbackSawyer(Sawyer.build(Sawyer.options_from({}), "sim", _world(), "arm").chain.home)
    arm = real(Sawyer, srv.port)
    yield srv, arm
    arm.close()
    srv.close()


def _world():
    from .fakes import FakeSim, FakeWorld

    return FakeWorld(FakeSim())


@pytest.fixture
def iiwa():
    from softlab_plugins.arms.chain import load_spec

    srv = LoopbackMoveIt(load_spec("lbr_iiwa14").home)
    arm = real(LbrIiwa, srv.port)
    yield srv, arm
    arm.close()
    srv.close()


def line_error(arm, Q, p0, p1):
    d = (p1 - p0) / np.linalg.norm(p1 - p0)
    P = np.array([arm.chain.pose(q)[0] for q in Q]) - p0
    return np.abs(P - np.outer(P @ d, d)).max()


# -- Sawyer: joint positions streamed from the arm's own IK ----------------------------------------------
def test_sawyer_pose_is_the_fk_of_the_measured_joints(sawyer):
    srv, arm = sawyer
    np.testing.assert_allclose(arm.joints(), srv.q)
    np.testing.assert_allclose(arm.pose()[0], arm.chain.pose(srv.q)[0])
    subs = [o for o in srv.ops if o["op"] == "subscribe"]
    assert subs[0] == {"op": "subscribe", "topic": "/robot/joint_states", "type": "sensor_msgs/JointState"}
    assert wait_for(lambda: any(o["op"] == "advertise" for o in srv.ops))
    adv = [o for o in srv.ops if o["op"] == "advertise"]
    assert adv == [{"op": "advertise", "topic": "/robot/limb/right/joint_command", "type": "intera_core_msgs/JointCommand"}]
    assert arm.commands == 0  # nothing commanded before the first move


def test_sawyer_moves_straight_in_position_mode(sawyer):
    srv, arm = sawyer
    p0, q0 = arm.pose()
    goal = p0 + [0.03, -0.02, -0.03]
    assert arm.move_to(goal, q0) is None
    assert arm.moving()
    assert wait_for(lambda: not arm.moving())
    assert wait_for(lambda: np.linalg.norm(arm.pose()[0] - goal) < 2e-5)
    cmd = [o["msg"] for o in srv.publishes() if o["topic"] == "/robot/limb/right/joint_command"]
    assert all(m["mode"] == 1 and m["names"] == arm.names and len(m["position"]) == 7 for m in cmd)
    assert line_error(arm, np.array([m["position"] for m in cmd]), p0, goal) < 1e-4
    n = arm.commands
    assert wait_for(lambda: arm.commands > n + 3)  # the hold goes on being republished
    np.testing.assert_allclose(srv.commands[-1], srv.commands[-2])


def test_sawyer_unreachable_goal_is_a_reason_and_nothing_moves(sawyer):
    srv, arm = sawyer
    why = arm.move_to([2.5, 0.0, 0.3], DOWN)
    assert why.startswith("unreachable")
    assert not arm.moving() and arm.commands == 0


def test_sawyer_stop_brakes_and_holds(sawyer):
    srv, arm = sawyer
    p0, q0 = arm.pose()
    assert arm.move_to(p0 + [0.0, 0.0, -0.1], q0, speed=0.05) is None
    assert wait_for(lambda: arm.pose()[0][2] < p0[2] - 0.01)
    arm.stop()
    assert wait_for(lambda: not arm.moving())
    n = len(srv.commands)
    assert wait_for(lambda: len(srv.commands) > n + 3)
    held = srv.commands[-1]
    np.testing.assert_allclose(srv.commands[-3], held, atol=1e-12)  # the hold republished
    z = arm.chain.pose(held)[0][2]
    assert p0[2] - 0.1 + 0.01 < z < p0[2] - 0.01


@pytest.mark.parametrize("bad", [
    {"name": ["right_j0"], "position": [0.0, 1.0]},
    {"name": [f"right_j{i}" for i in range(7)], "position": [0.0] * 6 + [float("nan")]},
    {"name": [f"right_j{i}" for i in range(7)], "position": [0.0] * 6 + [9.0]},
    {"name": [f"right_j{i}" for i in range(6)], "position": [0.0] * 6},
    {"name": [f"right_j{i}" for i in range(7)], "position": [0.0] * 6 + ["0"]},
    None,
])
def test_sawyer_malformed_joint_states_are_counted_and_the_last_good_kept(sawyer, bad):
    srv, arm = sawyer
    good = arm.joints()
    srv.silent = True
    srv.send_raw(json.dumps({"op": "publish", "topic": "/robot/joint_states", "msg": bad}).replace("NaN", "NaN"))
    assert wait_for(lambda: arm.malformed == 1)
    np.testing.assert_allclose(arm.joints(), good)


def test_a_joint_state_of_other_joints_only_is_ignored(sawyer):
    srv, arm = sawyer
    srv.publish("/robot/joint_states", {"name": ["head_pan"], "position": [0.3]})
    assert wait_for(lambda: arm.received > 5)
    assert arm.malformed == 0


def test_sawyer_stale_joint_states_are_a_fault():
    from softlab_plugins.arms.chain import load_spec

    srv = LoopbackSawyer(load_spec("sawyer").home)
    arm = real(Sawyer, srv.port)
    try:
        arm.joints()
        arm.link.joint_timeout_s = 0.05  # short only now: the first state may be slow on a loaded machine
        srv.silent = True
        assert wait_for(lambda: not arm.fresh())
        with pytest.raises(DeviceFault) as err:
            arm.pose()
        assert err.value.kind == "stale"
        p0, q0 = arm.chain.pose(arm.chain.home)
        with pytest.raises(DeviceFault):
            arm.move_to(p0 + [0, 0, -0.02], q0)
    finally:
        arm.close()
        srv.close()


def test_sawyer_nan_goal_is_refused(sawyer):
    _, arm = sawyer
    with pytest.raises(DeviceFault, match="not finite") as err:
        arm.move_to([float("nan"), 0, 0.3], DOWN)
    assert err.value.kind == "command"


def test_sawyer_close_unsubscribes_and_unadvertises():
    from softlab_plugins.arms.chain import load_spec

    srv = LoopbackSawyer(load_spec("sawyer").home)
    arm = real(Sawyer, srv.port)
    arm.joints()
    arm.close()
    assert wait_for(lambda: any(o["op"] == "unadvertise" for o in srv.ops))
    tail = [o for o in srv.ops if o["op"] in ("unsubscribe", "unadvertise")]
    assert tail == [{"op": "unsubscribe", "topic": "/robot/joint_states"},
                    {"op": "unadvertise", "topic": "/robot/limb/right/joint_command"}]
    srv.close()


def test_unreachable_rosbridge_is_a_connection_fault():
    with pytest.raises(DeviceFault) as err:
        real(Sawyer, 1, connect_timeout_s=0.5)
    assert err.value.kind == "connection"


# -- iiwa: MoveIt's Cartesian path, re-timed, executed ----------------------------------------------------
def test_iiwa_asks_moveit_for_the_straight_path_and_executes_it_on_the_arms_time_law(iiwa):
    srv, arm = iiwa
    p0, q0 = arm.pose()
    goal = p0 + [-0.03, 0.02, -0.03]
    assert arm.move_to(goal, q0) is None
    (req,) = srv.requests
    assert req["group_name"] == "manipulator" and req["link_name"] == "iiwa_link_ee"
    assert req["header"]["frame_id"] == "iiwa_link_0" and req["avoid_collisions"] is True
    wp = req["waypoints"][0]["position"]
    np.testing.assert_allclose([wp["x"], wp["y"], wp["z"]], goal - [-0.6, 0.0, 0.0], atol=1e-12)  # base frame
    assert wait_for(lambda: len(srv.goals) == 1)
    pts = srv.goals[0]["goal"]["trajectory"]["joint_trajectory"]["points"]
    t = np.array([p["time_from_start"]["secs"] + 1e-9 * p["time_from_start"]["nsecs"] for p in pts])
    assert (np.diff(t) > 0).all()
    from softlab_plugins.arms.cartesian import CartesianMove

    law = CartesianMove(p0, q0, goal, q0, arm.o.limits())
    assert abs(t[-1] - law.duration) < 1e-3  # MoveIt's 1 s per waypoint replaced by the arm's law
    assert arm.moving()
    assert wait_for(lambda: not arm.moving())
    assert arm.last_result["status"] == 3
    # the joint states that follow the result (they run on their own clock)
    assert wait_for(lambda: np.linalg.norm(arm.pose()[0] - goal) < 1e-4)


def test_iiwa_partial_cartesian_path_is_an_unreachable_outcome():
    from softlab_plugins.arms.chain import load_spec

    srv = LoopbackMoveIt(load_spec("lbr_iiwa14").home, reach_limit=0.6)  # an obstacle 60 % of the way, in MoveIt's scene
    arm = real(LbrIiwa, srv.port)
    try:
        p0, q0 = arm.pose()
        why = arm.move_to(p0 + [0.0, 0.0, -0.05], q0)
        assert why.startswith("unreachable") and "60%" in why  # 3 of the 5 steps of 1 cm
        assert srv.goals == [] and not arm.moving()
    finally:
        arm.close()
        srv.close()


def test_iiwa_stop_cancels_the_goal(iiwa):
    srv, arm = iiwa
    p0, q0 = arm.pose()
    assert arm.move_to(p0 + [0.0, 0.0, -0.1], q0, speed=0.05) is None
    assert wait_for(lambda: arm.pose()[0][2] < p0[2] - 0.01)
    arm.stop()
    assert wait_for(lambda: not arm.moving())
    assert srv.cancels[0]["id"] == srv.goals[0]["goal_id"]["id"]
    assert arm.last_result["status"] == 2
    assert arm.pose()[0][2] > p0[2] - 0.09


def test_iiwa_own_checks_come_first(iiwa):
    srv, arm = iiwa
    assert arm.move_to([2.5, 0.0, 0.3], DOWN).startswith("unreachable")
    assert srv.requests == []
    with pytest.raises(DeviceFault, match="not finite"):
        arm.move_to([0.0, 0.0, float("inf")], DOWN)


def test_iiwa_moveit_silence_is_a_connection_fault(iiwa, monkeypatch):
    srv, arm = iiwa
    monkeypatch.setattr(srv, "on_service", lambda ws, op: None)
    monkeypatch.setattr(arm.o.real, "service_timeout_s", 0.2)
    p0, q0 = arm.pose()
    with pytest.raises(DeviceFault, match="no answer") as err:
        arm.move_to(p0 + [0.0, 0.0, -0.02], q0)
    assert err.value.kind == "connection"


def test_retime_follows_the_phase_of_each_waypoint():
    from softlab_plugins.arms.cartesian import CartesianLimits, CartesianMove, check_path
    from softlab_plugins.arms.chain import Chain, load_spec

    chain = Chain(load_spec("lbr_iiwa14"))
    p0, q0 = chain.pose(chain.home)
    move = CartesianMove(p0, q0, p0 + [0.0, 0.05, -0.05], q0, CartesianLimits(speed=0.1))
    Q, us, why = check_path(chain, move, chain.home)
    assert why is None
    t, v = retime(chain, move, Q)
    for ti, u in zip(t, us):
        assert abs(move.phase(ti)[0] - u) < 1e-4
    assert (v[0] == 0).all() and (v[-1] == 0).all()


# -- the link's own faults ----------------------------------------------------------------------------
def test_a_closed_websocket_is_a_connection_fault(sawyer):
    srv, arm = sawyer
    arm.joints()
    srv.drop_clients()
    assert wait_for(lambda: arm.error is not None or not arm._thread.is_alive())
    with pytest.raises(DeviceFault) as err:
        arm.move_to(arm.chain.pose(arm.chain.home)[0], DOWN)
    assert err.value.kind == "connection"
    arm.safe_state()  # never raises, link or no link


def test_malformed_messages_in_a_row_are_a_fault(iiwa):
    srv, arm = iiwa
    arm.joints()
    for _ in range(arm.link.max_malformed):
        srv.send_raw("{not json")
    assert wait_for(lambda: arm.error is not None)
    with pytest.raises(DeviceFault, match="malformed") as err:
        arm.pose()
    assert err.value.kind == "connection"


def test_a_dead_link_thread_is_a_fault(sawyer, monkeypatch):
    srv, arm = sawyer

    def boom(raw):
        raise RuntimeError("bug in a handler")

    monkeypatch.setattr(arm, "on_message", boom)
    assert wait_for(lambda: not arm._thread.is_alive())
    with pytest.raises(DeviceFault, match="thread died") as err:
        arm.joints()
    assert err.value.kind == "connection"


def test_a_result_for_another_goal_is_ignored_and_a_malformed_one_counted(iiwa):
    srv, arm = iiwa
    arm.joints()
    srv.send_to("/execute_trajectory/result", {"status": {"goal_id": {"id": "someone-else"}, "status": 3}})
    srv.send_to("/execute_trajectory/result", {"status": {"status": "done"}})
    assert wait_for(lambda: arm.malformed == 1)
    assert arm.last_result is None


@pytest.mark.parametrize("opts", [{"url": "http://robot:9090"}, {"joint_timeout_s": float("nan")},
                                  {"command_topic": "not a topic"}, {"publish_rate_hz": 1e6}])
def test_sawyer_real_options_are_checked(opts):
    from pydantic import ValidationError

    with pytest.raises(ValidationError):
        Sawyer.options_from({"real": opts})


@pytest.mark.parametrize("opts", [{"joint_names": ["a"] * 7}, {"joint_names": ["a", "b"]}, {"link_name": "x y"},
                                  {"service_timeout_s": 0}])
def test_iiwa_real_options_are_checked(opts):
    from pydantic import ValidationError

    with pytest.raises(ValidationError):
        LbrIiwa.options_from({"real": opts})


def test_endpoints_name_the_rosbridge_socket():
    (ep,) = Sawyer.endpoints(Sawyer.options_from({"real": {"url": "ws://robot-pc:9191"}}))
    assert (ep.kind, ep.address, ep.port) == ("tcp", "robot-pc", 9191)


def test_sawyer_a_new_move_while_moving_brakes_first(sawyer):
    srv, arm = sawyer
    p0, q0 = arm.pose()
    assert arm.move_to(p0 + [0.0, 0.0, -0.1], q0, speed=0.1) is None
    first = arm._move
    assert wait_for(lambda: arm.pose()[0][2] < p0[2] - 0.02)
    mid = arm.pose()[0]
    assert arm.move_to(mid + [0.0, 0.03, 0.0], q0, speed=0.1) is None
    # the first move braked to rest before the second began where it stopped (no jump in velocity)
    assert first._brake is not None
    stopped = first.at(first.end_time)[0]
    np.testing.assert_allclose(arm._move.p0, stopped, atol=5e-5)
    assert stopped[2] > p0[2] - 0.1 + 0.01  # the first move did not finish
    assert wait_for(lambda: not arm.moving())
    assert abs(arm.pose()[0][1] - (stopped[1] + 0.03)) < 1e-4


def test_iiwa_a_new_move_while_moving_cancels_and_waits(iiwa):
    srv, arm = iiwa
    p0, q0 = arm.pose()
    assert arm.move_to(p0 + [0.0, 0.0, -0.1], q0, speed=0.05) is None
    assert wait_for(lambda: arm.pose()[0][2] < p0[2] - 0.01)
    assert arm.move_to(p0 + [0.0, 0.02, -0.02], q0, speed=0.1) is None
    assert wait_for(lambda: len(srv.goals) == 2)  # the server takes ops on its own thread
    assert len(srv.cancels) == 1
    assert srv.cancels[0]["id"] == srv.goals[0]["goal_id"]["id"]
    assert wait_for(lambda: not arm.moving())
    assert arm.last_result["status"] == 3


def test_iiwa_an_aborted_execution_is_a_fault_once(iiwa):
    srv, arm = iiwa
    srv.end_status = 4  # ABORTED (e.g. the controller's path tolerance)
    p0, q0 = arm.pose()
    assert arm.move_to(p0 + [0.0, 0.0, -0.02], q0, speed=0.1) is None

    def ended():
        try:
            return not arm.moving()
        except DeviceFault as exc:
            ended.fault = exc
            return True

    ended.fault = None
    assert wait_for(ended)
    assert ended.fault is not None and ended.fault.kind == "command" and "status 4" in str(ended.fault)
    assert not arm.moving()  # reported once; the link stays up


def test_sawyer_an_arm_that_stops_following_stops_the_stream():
    from softlab_plugins.arms.chain import load_spec

    srv = LoopbackSawyer(load_spec("sawyer").home)
    arm = real(Sawyer, srv.port, tracking_tolerance=0.01, tracking_timeout_s=0.1)
    try:
        p0, q0 = arm.pose()
        srv.follow = False  # e-stopped: the joint states stay where they are
        assert arm.move_to(p0 + [0.0, 0.0, -0.1], q0, speed=0.1) is None
        assert wait_for(lambda: arm.error is not None)
        n = len(srv.commands)
        with pytest.raises(DeviceFault, match="trailed") as err:
            arm.moving()
        assert err.value.kind == "command"
        r = arm.received
        assert wait_for(lambda: arm.received > r + 20)  # 0.1 s of joint states later ...
        assert len(srv.commands) == n  # ... nothing more was sent
    finally:
        arm.close()
        srv.close()


def test_retime_of_a_pure_rotation_uses_the_rotations_share():
    from softlab_plugins.arms.cartesian import CartesianLimits, CartesianMove, check_path
    from softlab_plugins.arms.chain import Chain, load_spec, mat_to_quat, quat_to_mat

    chain = Chain(load_spec("lbr_iiwa14"))
    p0, q0 = chain.pose(chain.home)
    Rz = np.array([[np.cos(0.4), -np.sin(0.4), 0], [np.sin(0.4), np.cos(0.4), 0], [0, 0, 1]])
    q1 = mat_to_quat(quat_to_mat(q0) @ Rz)  # 0.4 rad about the wrist's z, in place
    move = CartesianMove(p0, q0, p0, q1, CartesianLimits(angular_speed=0.5))
    Q, us, why = check_path(chain, move, chain.home)
    assert why is None and move.length == 0.0
    t, _ = retime(chain, move, Q)
    for ti, u in zip(t[1:-1], us[1:-1]):
        assert abs(move.phase(ti)[0] - u) < 1e-3
    assert abs(t[-1] - move.duration) < 1e-9

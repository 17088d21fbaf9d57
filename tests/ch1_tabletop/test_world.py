"""The ch. 1 tabletop world: Table 1.1's objects (sizes, masses, lying ones on their side), seeded placement,
the wrist following its target, the hand devices driving the scene's hand, an object knocked off the table,
and options refused at the boundary (NaN, inf, out of range) with one clear error line.

Sizes and masses are Table 1.1's (thesis §1.3.1; facts.md "Objects"); lying objects per footnote 3 of §1.3.2.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from softlab.api import TrialSpec
from softlab.errors import SoftlabError
from softlab_plugins.worlds.tabletop.objects import OBJECTS, TABLE_1_1, quat_to_mat
from softlab_plugins.worlds.tabletop.scene import TabletopSim, _support
from softlab_plugins.worlds.tabletop.world import TabletopOptions, TabletopWorld

from tests.cli_run import cli

# Table 1.1 (mm, g), as facts.md lists it
TABLE = {
    "chips_can": ((75, 250), 205), "cuboid_box": ((200, 100, 40), 51), "sugar_box": ((175, 89, 38), 514),
    "pudding_box": ((110, 89, 35), 187), "funnel": ((140, 140), 45), "bowling_pin": ((170,), 17),
    "big_funnel": ((150, 70), 96), "plastic_bowl": ((200, 75), 84), "hollow_box": ((220, 165, 45), 52),
    "plastic_toy": ((90,), 66), "teddy_bear": ((170,), 111), "small_cube": ((25,), 8),
    "lego_duplo": ((42, 30, 30), 13), "strawberry": ((55, 43.8), 18), "small_vial": ((20, 50), 15),
}


def trial(seed: int, **levels) -> TrialSpec:
    return TrialSpec(index=0, phase="test", participant="P01", levels=levels, codes={}, seed=seed)


def model_extent(sim: TabletopSim) -> np.ndarray:
    """The object's bounding box (m, world axes) from MuJoCo's compiled geoms (not from the catalogue)."""
    m, d = sim.model, sim.data
    ext = []
    for axis in np.eye(3):
        hi = max(_support(m.geom_type[g], m.geom_size[g], d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g], axis)
                 for g in sim._object_geoms)
        lo = -max(_support(m.geom_type[g], m.geom_size[g], d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g], -axis)
                  for g in sim._object_geoms)
        ext.append(hi - lo)
    return np.array(ext)


def test_the_catalogue_is_table_1_1():
    assert tuple(TABLE) == TABLE_1_1 and len(OBJECTS) == 15
    for name, (size_mm, grams) in TABLE.items():
        spec = OBJECTS[name]
        assert spec.mass == pytest.approx(grams / 1000.0, abs=1e-9)
        assert spec.size == pytest.approx(tuple(s / 1000.0 for s in size_mm), abs=1e-9)
        assert spec.approximation  # every approximation is written down
    lying = {n for n, s in OBJECTS.items() if s.lying}
    assert lying == {"chips_can", "funnel", "bowling_pin"}  # footnote 3
    assert {n for n, s in OBJECTS.items() if s.hollow} >= {"plastic_bowl", "hollow_box", "big_funnel"}


@pytest.mark.parametrize("name", TABLE_1_1)
def test_each_object_in_the_scene_has_table_1_1_mass_and_size(name):
    sim = TabletopSim(TabletopOptions(object=name, settle_s=0.0))
    sim.set_object_pose([0.0, 0.0, 0.3], [1.0, 0.0, 0.0, 0.0])  # in the air, axes aligned
    assert sim.model.body_subtreemass[sim._object] == pytest.approx(OBJECTS[name].mass, rel=1e-6)
    ext = model_extent(sim) * 1000.0  # mm: x, y, z of the resting pose
    size_mm, _ = TABLE[name]
    tol = 2.5  # mm: the staves' corners of a polygonal shell stand out of the round rim by up to 2 mm
    if name in ("chips_can", "funnel"):  # d, h lying: the axis along x
        d, h = size_mm
        assert ext == pytest.approx([h, d, d], abs=tol)
    elif name == "bowling_pin":
        assert ext[0] == pytest.approx(size_mm[0], abs=tol) and max(ext[1], ext[2]) < ext[0]
    elif name in ("big_funnel", "plastic_bowl", "small_vial"):  # d, h standing
        d, h = size_mm
        assert ext == pytest.approx([d, d, h], abs=tol)
    elif name == "strawberry":
        length, d = size_mm
        assert ext == pytest.approx([length, d, d], abs=tol)
    elif name in ("plastic_toy", "teddy_bear"):  # h only
        assert ext[2] == pytest.approx(size_mm[0], abs=tol)
    elif name == "small_cube":
        assert ext == pytest.approx([25, 25, 25], abs=tol)
    else:  # boxes: l × w × h
        assert ext == pytest.approx(size_mm, abs=tol)


def test_support_function_matches_points_on_each_primitive():
    """The lowest-point / extent support function against the extreme of points sampled on the surface."""
    import mujoco

    rng = np.random.default_rng(3)
    q = rng.normal(size=4)
    R = quat_to_mat(q / np.linalg.norm(q))
    pos = np.array([0.1, -0.2, 0.3])
    e = rng.normal(size=3)
    e /= np.linalg.norm(e)
    n = 200_000
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    t = rng.uniform(-1, 1, n)
    cases = {
        mujoco.mjtGeom.mjGEOM_BOX: (np.array([0.03, 0.02, 0.01]), np.sign(u) * [0.03, 0.02, 0.01]),
        mujoco.mjtGeom.mjGEOM_SPHERE: (np.array([0.02, 0, 0]), u * 0.02),
        mujoco.mjtGeom.mjGEOM_ELLIPSOID: (np.array([0.03, 0.02, 0.01]), u * [0.03, 0.02, 0.01]),
        mujoco.mjtGeom.mjGEOM_CAPSULE: (np.array([0.01, 0.04, 0]), u * 0.01 + np.outer(np.sign(t), [0, 0, 0.04])),
        mujoco.mjtGeom.mjGEOM_CYLINDER: (np.array([0.01, 0.04, 0]),
                                         np.column_stack([u[:, :2] / np.linalg.norm(u[:, :2], axis=1, keepdims=True)
                                                          * 0.01, np.sign(t) * 0.04])),
    }
    for kind, (size, local) in cases.items():
        world = local @ R.T + pos
        want = float(np.max(world @ e))
        assert _support(kind, size, R, pos, e) == pytest.approx(want, abs=2e-4), kind
        assert _support(kind, size, R, pos, e) >= want - 1e-12


def test_reset_is_deterministic_for_a_seed_and_places_the_object_at_rest_on_the_table():
    world = TabletopWorld(TabletopOptions())
    poses = []
    for seed in (11, 11, 12):
        world.reset(trial(seed, object="sugar_box"))
        poses.append(np.concatenate(world.sim.object_pose()))
        assert world.sim.object_on_table_surface()
        assert abs(world.sim.object_height_above_table()) < 0.002  # resting on the top (contact penetration)
        assert world.sim.contacts()["object_table"]
        p = world.sim.object_pose()[0]
        assert max(abs(p[0]), abs(p[1])) <= world.o.object_region + 0.01
    np.testing.assert_array_equal(poses[0], poses[1])
    assert np.linalg.norm(poses[0][:2] - poses[2][:2]) > 1e-3


def test_the_trial_level_object_and_option_levels_set_the_scene():
    world = TabletopWorld(TabletopOptions())
    world.reset(trial(1, object="pudding_box", finger_table_friction=1.2))
    assert world.sim.object_name == "pudding_box"
    assert world.sim.model.geom_friction[world.sim._table][0] == pytest.approx(1.2)
    with pytest.raises(SoftlabError, match="not valid tabletop options"):
        world.reset(trial(1, finger_table_friction=math.nan))
    with pytest.raises(SoftlabError, match="unknown tabletop object 'chips_cn'.*chips_can") as err:
        world.reset(trial(1, object="chips_cn"))
    assert "\n" not in str(err.value)  # one line
    # another object is another compiled scene, kept: switching back does not rebuild
    world.reset(trial(1, object="sugar_box"))
    model = world.sim.model
    world.reset(trial(2, object="pudding_box"))
    world.reset(trial(3, object="sugar_box"))
    assert world.sim.model is model
    with pytest.raises(SoftlabError, match="unknown tabletop object 'chips_cn'.*chips_can"):
        world.sim.reset("chips_cn", np.random.default_rng(0))


@pytest.mark.parametrize("name", ["chips_can", "funnel", "bowling_pin"])
def test_lying_objects_rest_on_their_side(name):
    rng = np.random.default_rng(4)
    sim = TabletopSim(TabletopOptions(object=name, settle_s=1.0))
    sim.reset(name, rng)
    axis = quat_to_mat(sim.object_pose()[1])[:, 0]  # the object's long axis (x in its frame)
    tilt = math.degrees(math.asin(min(1.0, abs(axis[2]))))
    assert tilt < 30.0  # horizontal (the funnel leans on its rim: ~25°; the pin on its belly and head)
    assert sim.object_on_table_surface() and sim.contacts()["object_table"]


def test_the_wrist_follows_its_target_and_nan_targets_are_refused():
    sim = TabletopSim(TabletopOptions(settle_s=0.0))
    sim.reset("small_cube", np.random.default_rng(0))
    q = np.array([math.cos(0.3), 0.0, math.sin(0.3), 0.0])
    start = np.asarray(sim.wrist_pose()[0])
    goal = np.array([0.1, -0.1, 0.3])
    for k in range(1, 301):  # 3 cm/s-ish glide over 0.3 s, as an arm moves
        sim.set_wrist_target(start + (goal - start) * k / 300, q)
        sim.step(0.001)
    sim.step(0.2)
    p, qq = sim.wrist_pose()
    assert np.linalg.norm(p - goal) < 1e-3  # the weld's sag under the hand's weight is ~0.02 mm
    assert abs(abs(float(np.dot(qq, q))) - 1.0) < 1e-5
    for bad in ([math.nan, 0, 0.3], [0, math.inf, 0.3]):
        with pytest.raises(SoftlabError, match="finite"):
            sim.set_wrist_target(bad, q)
    with pytest.raises(SoftlabError, match="not a rotation"):
        sim.set_wrist_target(goal, [0, 0, 0, 0])


def test_an_object_knocked_off_the_table_is_detected():
    """The hand sweeps the box over the table's edge: it falls, and the judge can tell."""
    sim = TabletopSim(TabletopOptions(settle_s=0.2))
    sim.reset("pudding_box", np.random.default_rng(0))
    edge = sim.o.table_size[0] / 2
    sim.set_object_pose([edge - 0.08, 0.0, 0.0175], [1.0, 0.0, 0.0, 0.0])
    sim.step(0.2)
    assert sim.object_on_table_surface()
    # fingers pointing down (pitch 90°), behind the box, then swept outwards along +x at 20 cm/s
    q = np.array([math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0])
    sim.teleport_wrist([edge - 0.25, 0.0, 0.17], q)
    sim.step(0.2)
    start = np.array([edge - 0.25, 0.0, 0.17])
    for k in range(1, 2001):
        sim.set_wrist_target(start + [0.4 * k / 2000, 0.0, 0.0], q)
        sim.step(0.001)
    sim.step(1.0)
    c = sim.contacts()
    assert not c["object_on_table_surface"] and not sim.object_on_table_surface()
    assert sim.object_height_above_table() < -0.1
    assert not c["object_table"]


def test_nan_inf_and_out_of_range_options_are_refused():
    for key, value in (("finger_table_friction", math.nan), ("camera_height", math.inf), ("depth_noise", -1e-3),
                       ("camera_height", 0.9), ("timestep", math.nan), ("table_size", (1.0, math.nan)),
                       ("park_position", (0.0, 0.3, math.inf)), ("object", "teddy")):
        with pytest.raises(ValidationError):
            TabletopOptions(**{key: value})
    with pytest.raises(ValidationError, match="right hand only"):
        TabletopOptions(hand="rbo_hand2", side="left")


@pytest.mark.parametrize("text, key", [
    ("finger_table_friction: .nan", "world.options.finger_table_friction"),
    ("camera_height: .inf", "world.options.camera_height"),
    ("camera_height: 0.9", "world.options.camera_height"),
    ("depth_noise: -0.01", "world.options.depth_noise"),
])
def test_a_bad_world_option_in_a_protocol_is_one_error_line_with_file_line_and_key(capsys, tmp_path, text, key):
    from pathlib import Path

    src = Path(__file__).resolve().parents[2] / "protocols" / "ch1_closures_rbo_hand2.yaml"
    body = src.read_text(encoding="utf-8").replace("  plugin: hand_free_space",
                                                   f"  plugin: tabletop\n  options:\n    {text}")
    path = tmp_path / "bad_world.yaml"
    path.write_text(body, encoding="utf-8")
    code, out, err = cli(capsys, "validate", path)
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1 and str(path) in lines[0] and key in lines[0]
    assert ":12:" in lines[0]  # the option's line


def test_a_hand_device_drives_the_scenes_hand_and_the_world_steps_arm_like_devices():
    from softlab_plugins.hands.pisa_iit_softhand.device import PisaIitSoftHand
    from softlab_plugins.hands.rbo_hand2.device import RboHand2

    world = TabletopWorld(TabletopOptions(settle_s=0.0))
    sim = world.sim
    hand = RboHand2.build({}, "sim", world, "hand")
    assert world.sim is sim and sim.hand == "rbo_hand2" and sim.model.nu == 7  # rebuilt for the rig's hand
    assert sim.delays[1] == pytest.approx(0.05)  # the valves' dead times came with it

    class Stepped:
        steps = 0.0

        def step(self, dt):
            self.steps += dt

    arm = Stepped()
    world.attach(arm)
    world.reset(trial(2, object="small_cube"))
    tips0 = sim.reference_points(["index_tip"])["index_tip"].copy()
    hand.set_closure(1.0)
    for _ in range(100):
        world.step(0.01)
    assert arm.steps == pytest.approx(1.0)
    closure = np.asarray(hand.closure())
    assert closure.shape == (7,) and np.all(closure > 0.9)
    assert np.linalg.norm(sim.reference_points(["index_tip"])["index_tip"] - tips0) > 0.02  # the finger curled
    hand.safe_state()
    assert np.all(sim.data.ctrl == 0.0)
    with pytest.raises(SoftlabError, match="finite"):
        hand.set_closure(math.nan)
    # the SoftHand (left) on a world built for the right SoftHand: the scene follows the rig
    world2 = TabletopWorld(TabletopOptions(settle_s=0.0))
    left = PisaIitSoftHand.build({"side": "left"}, "sim", world2, "hand")
    assert world2.sim.side == "left" and world2.o.side == "left"
    left.set_closure(0.5)
    assert world2.sim.data.ctrl[0] == pytest.approx(0.5)


def test_a_hand_held_flat_on_the_table_hits_it_with_the_wrist_first():
    """The F/T cylinder (d 75.4 mm) is wider than the palm is thick: the wrist collision of §1.4.1 is geometry."""
    sim = TabletopSim(TabletopOptions(settle_s=0.0))
    sim.reset("small_cube", np.random.default_rng(1))
    sim.set_object_pose([0.4, 0.3, 0.0126], [1.0, 0.0, 0.0, 0.0])
    level = np.array([1.0, 0.0, 0.0, 0.0])
    sim.teleport_wrist([0.0, 0.0, 0.2], level)
    assert sim.hand_lowest_point("wrist") < min(sim.hand_lowest_point("palm"), sim.hand_lowest_point("fingers"))
    start = 0.2
    goal = 0.2 - sim.hand_lowest_point("wrist") - 0.002
    for k in range(1, 1001):
        sim.set_wrist_target([0.0, 0.0, start + (goal - start) * k / 1000], level)
        sim.step(0.001)
    c = sim.contacts()
    assert c["wrist_table"] and not c["palm_table"] and not c["fingers_table"] and not c["hand_table"]
    np.testing.assert_array_equal(sim.wrist_wrench(), np.zeros(6))  # the sensor's own body: not on its tool side


def test_the_object_pose_in_the_wrist_frame():
    from softlab_plugins.worlds.tabletop.objects import axis_angle_quat, quat_mul

    sim = TabletopSim(TabletopOptions(settle_s=0.0))
    sim.reset("small_cube", np.random.default_rng(2))
    qw = axis_angle_quat([0.2, -0.5, 1.0], 0.7)
    sim.teleport_wrist([0.1, -0.2, 0.4], qw)
    qo = axis_angle_quat([1.0, 0.3, 0.0], -1.1)
    sim.set_object_pose([0.05, 0.1, 0.3], qo)
    p, q = sim.object_in_hand_pose()
    R = quat_to_mat(qw)
    np.testing.assert_allclose(R @ p + sim.wrist_pose()[0], [0.05, 0.1, 0.3], atol=1e-9)  # back to the world
    back = quat_mul(qw, q)
    assert abs(abs(float(np.dot(back, qo))) - 1.0) < 1e-9
    assert q[0] >= 0.0


def test_motion_capture_of_the_object_and_the_wrist():
    from softlab_plugins.sensors.mocap import MocapPose

    world = TabletopWorld(TabletopOptions(settle_s=0.0))
    world.reset(trial(4, object="small_vial"))
    obj = MocapPose.build({"body": "object"}, "sim", world, "mocap")
    wrist = MocapPose.build({"body": "wrist"}, "sim", world, "mocap")
    T = obj.pose()
    p, q = world.sim.object_pose()
    np.testing.assert_allclose(T[:3, 3], p, atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], quat_to_mat(q), atol=1e-12)
    np.testing.assert_allclose(wrist.pose()[:3, 3], world.sim.wrist_pose()[0], atol=1e-12)
    with pytest.raises(SoftlabError, match="tracks no body 'table'"):
        MocapPose.build({"body": "table"}, "sim", world, "mocap")

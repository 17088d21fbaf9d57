"""The CEM grasp planner on synthetic depth images of a box and a lying cylinder (pinhole model).

The objects' poses are known, so the planned grasp is checked against geometry: its centre lies on
the object, its axis crosses the object's short side, and the planner's actual width is the object's
width within 2 pixels (at 0.6 m and 145 px focal length a pixel is about 3.9 mm on the object).
"""

import math

import numpy as np
import pytest

from softlab.errors import SoftlabError
from softlab_plugins.grasp_planning.planner import PlannerConfig, plan, plan_grasp, why_no_grasp
from softlab_plugins.grasp_planning.sampler import antipodal_pairs, antipodal_pairs_reference, prepare

from softlab_plugins.grasp_planning.synthetic import camera, render, world_to_pixel

PX_TOL = 2.0


def _pixel_m(K, depth):
    return depth / K.fx


def _in_object_frame(p, centre, yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    d = np.asarray(p[:2], float) - np.asarray(centre, float)
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])


def _short_side_angle(axis, yaw):
    """Angle (deg) between the grasp axis and the object's short (y) direction, lines not arrows."""
    short = np.array([-math.sin(yaw), math.cos(yaw)])
    return math.degrees(math.acos(min(1.0, abs(float(np.dot(axis[:2], short))))))


@pytest.mark.parametrize("yaw", [0.0, 0.5, -1.2])
def test_box_grasp_crosses_the_short_side_at_the_object_width(yaw):
    size, centre = (0.20, 0.10, 0.04), (0.03, -0.02)
    K, pose = camera()
    depth = render(K, pose, [{"kind": "box", "size": size, "centre": centre, "yaw": yaw}])
    g = plan_grasp(depth, K, pose, width=0.13, rng=np.random.default_rng(3))
    assert g is not None
    local = _in_object_frame(g.center, centre, yaw)
    assert abs(local[0]) < size[0] / 2 and abs(local[1]) < size[1] / 2, local
    assert 0.0 < g.center[2] < size[2]
    assert _short_side_angle(g.axis, yaw) < 10.0
    px = _pixel_m(K, 0.6 - size[2])
    assert abs(g.width - size[1]) < PX_TOL * px, (g.width, size[1])
    assert abs(g.info["contact_width"] - size[1]) < PX_TOL * px
    assert g.quality > 0.5 and np.allclose(g.approach, [0, 0, -1])
    # the image grasp and the world grasp are the same point
    uv = world_to_pixel(K, pose, g.center)
    assert np.allclose(uv, [g.grasp.u, g.grasp.v], atol=1e-6)


@pytest.mark.parametrize("yaw", [0.0, -0.3, 2.0])
def test_lying_cylinder_grasp_crosses_it_at_its_diameter(yaw):
    r, length, centre = 0.0375, 0.25, (-0.04, 0.03)  # the chips can of Table 1.1, lying on its side
    K, pose = camera()
    depth = render(K, pose, [{"kind": "cylinder", "radius": r, "length": length, "centre": centre, "yaw": yaw}])
    g = plan_grasp(depth, K, pose, width=0.13, rng=np.random.default_rng(5))
    assert g is not None
    local = _in_object_frame(g.center, centre, yaw)
    assert abs(local[0]) < length / 2 and abs(local[1]) < r, local
    assert 0.0 < g.center[2] < 2 * r
    assert _short_side_angle(g.axis, yaw) < 10.0
    assert abs(g.width - 2 * r) < PX_TOL * _pixel_m(K, 0.6 - r), (g.width, 2 * r)


def test_the_object_that_the_jaws_cannot_span_has_no_grasp():
    K, pose = camera()
    depth = render(K, pose, [{"kind": "box", "size": (0.16, 0.15, 0.03), "centre": (0.0, 0.0)}])
    res = plan(depth, K, pose, width=0.10, rng=np.random.default_rng(0))
    assert res.grasp is None and "jaw width" in res.reason


def test_empty_and_flat_images_give_none_with_a_reason():
    K, pose = camera()
    rng = np.random.default_rng(0)
    empty = np.zeros((K.height, K.width), np.float32)
    assert plan_grasp(empty, K, pose, width=0.1, rng=rng) is None
    assert "no returns" in why_no_grasp(empty, K, pose, width=0.1, rng=rng)
    flat = render(K, pose, [])
    assert plan_grasp(flat, K, pose, width=0.1, rng=rng) is None
    assert "above the table" in why_no_grasp(flat, K, pose, width=0.1, rng=rng)


def test_same_seed_same_grasp_and_candidates():
    K, pose = camera()
    depth = render(K, pose, [{"kind": "box", "size": (0.2, 0.1, 0.04), "centre": (0.0, 0.01), "yaw": 0.3}])
    a = plan(depth, K, pose, width=0.13, rng=np.random.default_rng(11))
    b = plan(depth, K, pose, width=0.13, rng=np.random.default_rng(11))
    assert np.array_equal(a.evaluated, b.evaluated)
    assert np.array_equal(a.grasp.center, b.grasp.center) and a.grasp.quality == b.grasp.quality


def test_cem_runs_the_configured_numbers_of_samples():
    K, pose = camera()
    depth = render(K, pose, [{"kind": "box", "size": (0.2, 0.1, 0.04), "centre": (0.0, 0.0)}])
    res = plan(depth, K, pose, width=0.13, rng=np.random.default_rng(0))
    it = res.evaluated[:, 4]
    assert np.count_nonzero(it == 0) == 250 and all(np.count_nonzero(it == k) == 50 for k in (1, 2, 3))
    cfg = PlannerConfig(n_seed=40, n_gmm_samples=10, n_iters=1)
    res = plan(depth, K, pose, width=0.13, rng=np.random.default_rng(0), config=cfg)
    assert len(res.evaluated) == 50


def test_vectorised_sampler_finds_the_same_pairs_as_the_loop():
    K, pose = camera(80, 60)
    depth = render(K, pose, [{"kind": "box", "size": (0.2, 0.1, 0.04), "centre": (0.0, 0.0), "yaw": 0.4}])
    scene = prepare(depth, K, pose)
    fast = antipodal_pairs(scene, width=0.13)
    slow = antipodal_pairs_reference(scene, width=0.13)
    key = lambda p1, p2: sorted(map(tuple, np.c_[p1, p2].tolist()))  # noqa: E731
    assert len(fast[0]) > 20
    assert key(*fast) == key(*slow)


def test_actual_width_neglects_the_lower_part():
    """§1.2.1: a narrow block on a wide base, grasped across the block. With an ε that reaches the block's
    top (the jaw plane is 15 mm below it) but not the base, the actual width is the block's; with an ε
    reaching the base, the base's."""
    from softlab_plugins.grasp_planning.align import planned_actual_width

    K, pose = camera()
    shapes = [{"kind": "box", "size": (0.20, 0.12, 0.02), "centre": (0.0, 0.0)},
              {"kind": "box", "size": (0.15, 0.05, 0.07), "centre": (0.0, 0.0)}]
    depth = render(K, pose, shapes)
    g = plan_grasp(depth, K, pose, width=0.08, rng=np.random.default_rng(2))
    assert g is not None and _short_side_angle(g.axis, 0.0) < 10.0
    px = _pixel_m(K, 0.6 - 0.07)
    assert abs(planned_actual_width(g, 0.02) - 0.05) < PX_TOL * px
    assert abs(planned_actual_width(g, 0.06) - 0.12) < PX_TOL * _pixel_m(K, 0.58)


def test_two_objects_the_grasp_is_on_one_of_them():
    K, pose = camera()
    shapes = [{"kind": "box", "size": (0.1, 0.06, 0.04), "centre": (-0.1, 0.0), "yaw": 0.2},
              {"kind": "cylinder", "radius": 0.03, "length": 0.12, "centre": (0.1, 0.02), "yaw": 1.0}]
    g = plan_grasp(render(K, pose, shapes), K, pose, width=0.10, rng=np.random.default_rng(4))
    assert g is not None
    on_box = np.all(np.abs(_in_object_frame(g.center, (-0.1, 0.0), 0.2)) < [0.05, 0.03])
    on_cyl = np.all(np.abs(_in_object_frame(g.center, (0.1, 0.02), 1.0)) < [0.06, 0.03])
    assert on_box or on_cyl


@pytest.mark.parametrize("bad, what", [
    ("nan", "NaN"), ("ndim", "2-D"), ("neg", "negative"), ("shape", "does not match"),
])
def test_bad_depth_images_are_refused(bad, what):
    K, pose = camera()
    d = render(K, pose, [])
    if bad == "nan":
        d[3, 4] = np.nan
    elif bad == "ndim":
        d = d[None]
    elif bad == "neg":
        d[0, 0] = -0.1
    else:
        d = d[:, :-1]
    with pytest.raises(SoftlabError, match=what):
        plan_grasp(d, K, pose, width=0.1, rng=np.random.default_rng(0))


@pytest.mark.parametrize("kwargs, what", [
    ({"width": float("nan")}, "jaw width"), ({"width": 2.0}, "jaw width"),
    ({"config": {"n_seed": 0}}, "n_seed"), ({"config": {"bogus": 1}}, "unknown key"),
    ({"config": {"friction": float("inf")}}, "friction"), ({"pose": np.full((4, 4), np.nan)}, "camera_pose"),
    ({"pose": np.diag([2.0, 1, 1, 1])}, "rigid"), ({"rng": 3}, "Generator"), ({"K": {"fx": 1}}, "Intrinsics"),
])
def test_bad_arguments_are_refused(kwargs, what):
    K, pose = camera()
    d = render(K, pose, [{"kind": "box", "size": (0.2, 0.1, 0.04), "centre": (0.0, 0.0)}])
    args = {"width": 0.1, "rng": np.random.default_rng(0), "config": None}
    args.update({k: v for k, v in kwargs.items() if k not in ("pose", "K")})
    with pytest.raises(SoftlabError, match=what):
        plan_grasp(d, kwargs.get("K", K), kwargs.get("pose", pose), **args)


def test_a_camera_pose_below_the_objects_says_so():
    """A camera given 0.5 m above the table that is really 0.6 m up sees everything 10 cm below the table."""
    from softlab_plugins.grasp_planning.planner import top_down_pose

    K, pose = camera()
    d = render(K, pose, [{"kind": "box", "size": (0.2, 0.1, 0.04), "centre": (0.0, 0.0)}])
    why = why_no_grasp(d, K, top_down_pose(0.5), width=0.1, rng=np.random.default_rng(0))
    assert "highest point is -60 mm" in why and "camera pose" in why


def test_a_speck_near_the_lens_does_not_set_the_jaw_opening():
    """One pixel reading 1 mm (dust on the lens) would make the opening in pixels 500× too long."""
    K, pose = camera()
    d = render(K, pose, [{"kind": "box", "size": (0.2, 0.1, 0.04), "centre": (0.0, 0.0)}])
    d[5, 5] = 0.001
    res = plan(d, K, pose, width=0.13, rng=np.random.default_rng(0))
    assert res.scene.near == pytest.approx(0.56, abs=1e-6)
    assert abs(res.grasp.width - 0.1) < PX_TOL * _pixel_m(K, 0.56)

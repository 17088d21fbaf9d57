"""The tabletop's ray-cast depth camera against geometry computed by hand, and the depth files.

A flat table at height h reads h at every pixel (depth along the optical axis) and h / cos θ along each
pixel's ray; a box of known height reads h − its height inside its top face's footprint, which
``Intrinsics.project`` predicts; the vectorised mj_multiRay equals one mj_ray per pixel; noise is
seeded; no hit reads 0; PNG (16-bit mm) and NPY round-trip (and Pillow, an independent reader, agrees).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from softlab.errors import SoftlabError
from softlab_plugins.worlds.tabletop import (depth_from_rows, load_depth_npy, load_depth_png, save_depth_npy,
                                             save_depth_png)
from softlab_plugins.worlds.tabletop.scene import TabletopSim
from softlab_plugins.worlds.tabletop.world import TabletopOptions, TabletopWorld

OFF_VIEW = ([1.2, 1.2, -0.7], [1.0, 0.0, 0.0, 0.0])  # on the floor, far outside the image


def scene(**options) -> TabletopSim:
    o = TabletopOptions(**{"depth_noise": 0.0, "settle_s": 0.0, **options})
    sim = TabletopSim(o)
    sim.reset("cuboid_box", np.random.default_rng(0))
    return sim


@pytest.mark.parametrize("height, fovy", [(0.55, 45.0), (0.70, 60.0)])
def test_a_flat_table_reads_its_height_at_every_pixel_and_h_over_cos_along_the_rays(height, fovy):
    sim = scene(camera_height=height, fovy_deg=fovy, image_width=64, image_height=48, table_size=(1.6, 1.2))
    sim.set_object_pose(*OFF_VIEW)
    cam = sim.depth_camera
    depth = cam.capture()
    assert depth.dtype == np.float32 and depth.shape == (48, 64)
    np.testing.assert_allclose(depth, height, atol=1e-6)
    K = cam.intrinsics
    u, v = np.meshgrid(np.arange(64.0), np.arange(48.0))
    cos = 1.0 / np.sqrt(1.0 + ((u - K.cx) / K.fx) ** 2 + ((v - K.cy) / K.fy) ** 2)
    np.testing.assert_allclose(cam.ranges(), height / cos, rtol=1e-9)
    # the corner rays are off the axis by half the diagonal field of view
    assert cos.min() < math.cos(math.radians(fovy / 2))
    # deprojected with the camera pose, every pixel lies on the table top (z = 0)
    pts = K.deproject(u, v, depth.astype(float)).reshape(-1, 3)
    world = pts @ cam.camera_pose[:3, :3].T + cam.camera_pose[:3, 3]
    np.testing.assert_allclose(world[:, 2], 0.0, atol=1e-5)


def test_a_box_of_known_height_gives_the_depth_step_and_its_footprint_in_pixels():
    sim = scene(camera_height=0.6, image_width=160, image_height=120)
    box = (0.200, 0.100, 0.040)
    cx, cy = 0.03, -0.02
    sim.set_object_pose([cx, cy, box[2] / 2], [1.0, 0.0, 0.0, 0.0])
    cam = sim.depth_camera
    depth = cam.capture().astype(float)
    # the top face's corners in the image (world -> camera -> pixels)
    T = np.linalg.inv(cam.camera_pose)
    corners = np.array([[cx + sx * box[0] / 2, cy + sy * box[1] / 2, box[2]] for sx in (-1, 1) for sy in (-1, 1)])
    px = cam.intrinsics.project(corners @ T[:3, :3].T + T[:3, 3])
    u0, v0 = px.min(axis=0)
    u1, v1 = px.max(axis=0)
    u, v = np.meshgrid(np.arange(160.0), np.arange(120.0))
    inside = (u > u0 + 1) & (u < u1 - 1) & (v > v0 + 1) & (v < v1 - 1)
    outside = (u < u0 - 3) | (u > u1 + 3) | (v < v0 - 3) | (v > v1 + 3)  # beyond the sides seen in perspective
    assert inside.sum() > 500
    np.testing.assert_allclose(depth[inside], 0.6 - box[2], atol=1e-6)
    np.testing.assert_allclose(depth[outside], 0.6, atol=1e-6)
    # the footprint: the pixels at the box's top height cover the projected face to within its border
    top = np.abs(depth - (0.6 - box[2])) < 1e-4
    area = (u1 - u0) * (v1 - v0)
    perimeter = 2 * ((u1 - u0) + (v1 - v0))
    assert abs(top.sum() - area) < perimeter  # at most one pixel's row around
    # the pixel at the box's centre
    c = cam.intrinsics.project((T[:3, :3] @ [cx, cy, box[2]] + T[:3, 3]))
    assert depth[int(round(c[1])), int(round(c[0]))] == pytest.approx(0.56, abs=1e-6)


def test_a_turned_camera_turns_the_image():
    """camera_yaw_deg 90: the box's long side (world x) runs along the image's v instead of its u."""
    counts = {}
    for yaw in (0.0, 90.0):
        sim = scene(camera_yaw_deg=yaw, image_width=120, image_height=120)
        sim.set_object_pose([0.0, 0.0, 0.02], [1.0, 0.0, 0.0, 0.0])  # the cuboid box, 200 × 100 mm
        top = np.abs(sim.depth_camera.capture() - 0.56) < 1e-4
        rows, cols = np.nonzero(top)
        counts[yaw] = (np.ptp(cols) + 1, np.ptp(rows) + 1)  # (extent along u, along v) in pixels
    (u0, v0), (u90, v90) = counts[0.0], counts[90.0]
    assert u0 > 1.8 * v0 and v90 > 1.8 * u90
    assert abs(u0 - v90) <= 1 and abs(v0 - u90) <= 1


def test_the_camera_sees_the_hand_when_it_is_in_view_and_not_when_parked():
    sim = scene(image_width=40, image_height=30)
    _, ids = sim.depth_camera.cast()
    hand = np.flatnonzero((sim.kind >= 1) & (sim.kind <= 3))
    assert not np.isin(ids, hand).any()  # parked out of view
    sim.teleport_wrist([-0.05, 0.0, 0.3], [1.0, 0.0, 0.0, 0.0])
    depth, ids = sim.depth_camera.cast()
    seen = np.isin(ids, hand)
    assert seen.sum() > 20
    assert np.all((depth[seen] > 0.2) & (depth[seen] < 0.36))  # 0.3 m below the camera, give or take the hand


def test_multiray_equals_one_mj_ray_per_pixel():
    import mujoco

    sim = scene(image_width=16, image_height=12)
    sim.reset("plastic_bowl", np.random.default_rng(5))
    cam = sim.depth_camera
    fast, ids = cam.cast()
    slow = np.zeros_like(fast)
    dirs = cam._dirs.reshape(-1, 3)
    g = np.zeros(1, dtype=np.int32)
    for k, vec in enumerate(dirs):
        slow.flat[k] = mujoco.mj_ray(sim.model, sim.data, cam._origin, vec, None, 1, -1, g)
        assert g[0] == ids.flat[k]
    np.testing.assert_allclose(fast, slow, rtol=1e-12, atol=1e-12)
    assert np.any(np.isin(ids, sim._object_geoms))  # the bowl is in view


def test_depth_noise_is_gaussian_seeded_per_trial_and_never_negative():
    world = TabletopWorld(TabletopOptions(depth_noise=0.004, image_width=160, image_height=120, settle_s=0.0))
    from softlab.api import TrialSpec

    def shot(seed):
        world.reset(TrialSpec(index=0, phase="t", participant="P", levels={"object": "small_cube"}, codes={},
                              seed=seed))
        return world.sim.depth_camera.capture(), world.sim.depth_camera.cast()[0]

    a, clean = shot(7)
    b, _ = shot(7)
    c, _ = shot(8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    err = (a - clean)[clean > 0]
    assert abs(float(err.mean())) < 3 * 0.004 / math.sqrt(err.size)
    assert float(err.std()) == pytest.approx(0.004, rel=0.05)
    assert a.min() >= 0.0


def test_pixels_without_a_hit_read_zero():
    # at the table's corner looking down: part of the view sees only the floor, beyond max_range
    sim = scene(camera_x=0.5, camera_y=0.4, camera_height=0.6, max_range=1.0, image_width=40, image_height=30)
    depth = sim.depth_camera.capture()
    assert np.any(depth == 0.0) and np.any(depth > 0.0)
    assert depth[depth > 0].max() <= 1.0
    # the quadrant over the table (x < 0.5, y < 0.4 in the world: image left, image bottom) hits it
    assert np.all(depth[-5:, :5] == pytest.approx(0.6, abs=1e-6))
    assert np.all(depth[:5, -5:] == 0.0)


def test_depth_files_round_trip_as_png_mm_and_npy(tmp_path):
    rng = np.random.default_rng(9)
    depth = rng.uniform(0.3, 1.5, (12, 16)).astype(np.float32)
    depth[0, :4] = 0.0  # no return
    p = save_depth_png(tmp_path / "d.png", depth)
    back = load_depth_png(p)
    assert back.shape == depth.shape and back.dtype == np.float32
    np.testing.assert_allclose(back, depth, atol=0.0005 + 1e-7)  # millimetres
    assert np.all(back[0, :4] == 0.0)
    from PIL import Image  # an independent PNG reader (matplotlib's dependency)

    with Image.open(p) as im:
        mm = np.asarray(im).astype(np.int64)
    np.testing.assert_array_equal(mm, np.rint(depth.astype(np.float64) * 1000).astype(np.int64))
    n = save_depth_npy(tmp_path / "d.npy", depth)
    np.testing.assert_array_equal(load_depth_npy(n), depth)
    with pytest.raises(SoftlabError, match="NaN"):
        save_depth_png(tmp_path / "bad.png", np.full((4, 4), np.nan))
    with pytest.raises(SoftlabError, match="16-bit"):
        save_depth_png(tmp_path / "far.png", np.full((4, 4), 70.0))
    (tmp_path / "x.png").write_bytes(b"not a png")
    with pytest.raises(SoftlabError, match="not a PNG"):
        load_depth_png(tmp_path / "x.png")


def test_a_recorded_depth_stream_becomes_the_image_again():
    rng = np.random.default_rng(10)
    depth = rng.uniform(0.4, 0.7, (6, 8)).astype(np.float32)
    order = rng.permutation(6)  # rows in any order
    rows = {"v": order.astype(float), **{f"u{u}": depth[order, u] for u in range(8)}}
    np.testing.assert_array_equal(depth_from_rows(rows), depth)
    with pytest.raises(SoftlabError, match="once each"):
        depth_from_rows({**rows, "v": np.zeros(6)})
    with pytest.raises(SoftlabError, match="u0"):
        depth_from_rows({"v": rows["v"], "u1": rows["u1"]})
    with pytest.raises(SoftlabError, match="NaN"):
        depth_from_rows({**rows, "u3": np.full(6, np.nan)})


def test_the_depth_camera_device_reads_the_worlds_camera():
    from softlab_plugins.sensors.depth_camera import DepthCamera

    world = TabletopWorld(TabletopOptions(image_width=80, image_height=60, settle_s=0.0))
    cam = DepthCamera.build({}, "sim", world, "camera")
    world.reset(None)
    img = cam.capture()
    assert img.shape == (60, 80) and cam.intrinsics.width == 80
    np.testing.assert_array_equal(cam.camera_pose, world.sim.depth_camera.camera_pose)
    with pytest.raises(SoftlabError, match="simulated world"):
        DepthCamera.build({}, "sim", None, "camera")

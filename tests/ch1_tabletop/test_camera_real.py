"""The depth_camera's real backend over a loopback rosbridge server (the ch. 4 one, speaking the same JSON).

sensor_msgs/Image in 32FC1 (m) and 16UC1 (mm), either byte order, base64 or a list of bytes, with the
row padding of ``step``; CameraInfo's K. Everything that is not a depth image is refused at the boundary
as a reading fault naming it (size, encoding, NaN/inf under ``nonfinite: refuse``, negative, too far,
a K with zero focal length or NaN), until a good one comes; no image is a stale fault; a dropped link a
connection fault. REP 118's "no return" (0 mm, NaN) reads 0.
"""

from __future__ import annotations

import base64
import math

import numpy as np
import pytest
from pydantic import ValidationError

from softlab.errors import DeviceFault
from softlab_plugins.methods.cooperative_grasp.rehearsal import RosbridgeServer
from softlab_plugins.sensors.depth_camera import DepthCamera, RosbridgeDepthCamera, RosbridgeDepthOptions

from tests.ch4.loopback import wait_for

IMAGE, INFO = "/camera/depth/image_raw", "/camera/depth/camera_info"


def info_msg(w=4, h=3, fx=100.0, fy=100.0, cx=1.5, cy=1.0, key="K"):
    return {"header": {}, "width": w, "height": h, key: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]}


def image_msg(depth, encoding="32FC1", big=False, pad=0, as_list=False):
    depth = np.asarray(depth)
    h, w = depth.shape
    dtype = (">" if big else "<") + ("f4" if encoding == "32FC1" else "u2")
    px = (depth if encoding == "32FC1" else np.rint(depth * 1000)).astype(dtype)
    rows = np.zeros((h, w * px.itemsize + pad), np.uint8)
    rows[:, :w * px.itemsize] = px.view(np.uint8).reshape(h, -1)
    raw = rows.tobytes()
    data = list(raw) if as_list else base64.b64encode(raw).decode()
    return {"header": {}, "height": h, "width": w, "encoding": encoding, "is_bigendian": int(big),
            "step": w * px.itemsize + pad, "data": data}


@pytest.fixture
def camera():
    srv = RosbridgeServer()
    dev = RosbridgeDepthCamera(RosbridgeDepthOptions(url=f"ws://127.0.0.1:{srv.port}", stale_timeout_s=0.3),
                               role="camera")
    try:
        assert wait_for(lambda: sum(o.get("op") == "subscribe" for o in srv.ops) == 2)
        yield srv, dev
    finally:
        dev.close()
        srv.close()


def test_it_subscribes_to_image_and_info_and_reads_both_encodings(camera):
    srv, dev = camera
    subs = {o["topic"]: o["type"] for o in srv.ops if o["op"] == "subscribe"}
    assert subs == {IMAGE: "sensor_msgs/Image", INFO: "sensor_msgs/CameraInfo"}
    with pytest.raises(DeviceFault, match="since connecting") as err:
        dev.capture()
    assert err.value.kind == "stale"
    rng = np.random.default_rng(1)
    depth = rng.uniform(0.4, 0.8, (3, 4)).astype(np.float32)
    depth[0, 0] = 0.0
    srv.publish(INFO, info_msg())
    assert wait_for(lambda: dev._K is not None)  # else the info message could be the one the loop's wait sees
    for enc, big, pad, as_list in (("32FC1", False, 0, False), ("32FC1", True, 4, False), ("16UC1", False, 2, False),
                                   ("16UC1", True, 0, True)):
        n = dev.received
        srv.publish(IMAGE, image_msg(depth, enc, big, pad, as_list))
        assert wait_for(lambda: dev.received > n)
        got = dev.capture()
        assert got.dtype == np.float32 and got.shape == (3, 4)
        np.testing.assert_allclose(got, depth, atol=1e-7 if enc == "32FC1" else 0.0005 + 1e-7)
        assert got[0, 0] == 0.0
    K = dev.intrinsics
    assert (K.width, K.height, K.fx, K.cx, K.cy) == (4, 3, 100.0, 1.5, 1.0)
    np.testing.assert_allclose(dev.camera_pose[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-12)  # looks down
    srv.publish(INFO, info_msg(key="k", fx=120.0))  # ROS 2 spells it k
    assert wait_for(lambda: dev.intrinsics.fx == 120.0)


def test_nan_pixels_are_no_return_by_rep_118():
    from softlab_plugins.sensors.depth_camera import depth_from_image

    d = np.array([[0.5, np.nan], [np.inf, -np.inf]], np.float32)
    got = depth_from_image(image_msg(d))
    np.testing.assert_array_equal(got, [[0.5, 0.0], [0.0, 0.0]])


def b64(n):
    return base64.b64encode(bytes(n)).decode()


@pytest.mark.parametrize("topic, msg, why", [
    (IMAGE, {**image_msg(np.ones((3, 4))), "encoding": "rgb8"}, "not a depth encoding"),
    (IMAGE, {**image_msg(np.ones((3, 4))), "data": b64(47)}, "47 bytes"),
    (IMAGE, {**image_msg(np.ones((3, 4))), "step": 3}, "step"),
    (IMAGE, {**image_msg(np.ones((3, 4))), "height": 0}, "height"),
    (IMAGE, {**image_msg(np.ones((3, 4))), "width": 4.0}, "width is not an integer"),
    (IMAGE, {**image_msg(np.ones((3, 4))), "data": "%%%"}, "not base64"),
    (IMAGE, {**image_msg(np.ones((3, 4))), "data": [300] * 48}, "not of bytes"),
    (IMAGE, image_msg(np.full((3, 4), -0.5)), "negative"),
    (IMAGE, image_msg(np.full((3, 4), 12.0)), "max_depth_m"),
    (IMAGE, image_msg(np.full((3, 4), 60.0), "16UC1"), "max_depth_m"),
    (INFO, info_msg(fx=0.0), "focal"),
    (INFO, {**info_msg(), "K": [100.0, 0, 1.5, 0, math.nan, 1.0, 0, 0, 1]}, "not finite"),
    (INFO, {**info_msg(), "K": [100.0, 0, 1.5]}, "nine numbers"),
    (INFO, {**info_msg(), "K": [100.0, 2.0, 1.5, 0, 100.0, 1.0, 0, 0, 1]}, "skew"),
])
def test_a_bad_message_is_a_reading_fault_until_a_good_one_comes(camera, topic, msg, why):
    srv, dev = camera
    good = np.full((3, 4), 0.6, np.float32)
    srv.publish(INFO, info_msg())
    srv.publish(IMAGE, image_msg(good))
    assert wait_for(lambda: dev._depth is not None and dev._K is not None)
    srv.publish(topic, msg)
    assert wait_for(lambda: dev.malformed == 1)
    with pytest.raises(DeviceFault, match=why) as err:
        dev.capture()
    assert err.value.kind == "reading" and err.value.device == "camera"
    srv.publish(topic, info_msg() if topic == INFO else image_msg(good))
    assert wait_for(lambda: dev._bad is None)
    np.testing.assert_array_equal(dev.capture(), good)


def test_nonfinite_refuse_and_a_size_mismatch_with_the_info_are_refused():
    srv = RosbridgeServer()
    dev = RosbridgeDepthCamera(RosbridgeDepthOptions(url=f"ws://127.0.0.1:{srv.port}", nonfinite="refuse"))
    try:
        assert wait_for(lambda: sum(o.get("op") == "subscribe" for o in srv.ops) == 2)
        srv.publish(INFO, info_msg(w=5))
        srv.publish(IMAGE, image_msg(np.array([[0.5, np.nan, 0.5, 0.5]] * 3, np.float32)))
        assert wait_for(lambda: dev.malformed == 1)
        with pytest.raises(DeviceFault, match="NaN or infinite"):
            dev.capture()
        srv.publish(IMAGE, image_msg(np.full((3, 4), 0.5, np.float32)))
        assert wait_for(lambda: dev._bad is None and dev._depth is not None)
        with pytest.raises(DeviceFault, match="camera info says 5×3") as err:
            dev.capture()
        assert err.value.kind == "reading"
    finally:
        dev.close()
        srv.close()


def test_it_goes_stale_and_a_dropped_link_is_a_connection_fault(camera):
    srv, dev = camera
    srv.publish(INFO, info_msg())
    srv.publish(IMAGE, image_msg(np.full((3, 4), 0.6, np.float32)))
    assert wait_for(lambda: dev._depth is not None)
    assert wait_for(lambda: _raises(dev.capture) == "stale", cap=2.0)
    srv.drop_clients()
    assert wait_for(lambda: _raises(dev.capture) == "connection", cap=3.0)


def test_options_are_checked_at_the_boundary():
    for bad in ({"url": "http://robot:9090"}, {"image_topic": "camera depth"}, {"position": (0.0, 0.0, math.nan)},
                {"quaternion": (0.0, 0.0, 0.0, 0.0)}, {"max_depth_m": math.inf}, {"position": (0, 0, 50.0)}):
        with pytest.raises(ValidationError):
            RosbridgeDepthOptions(**bad)
    ep = DepthCamera.endpoints(DepthCamera.Options(real={"url": "ws://robot-pc:9191"}))
    assert ep[0].address == "robot-pc" and ep[0].port == 9191


def _raises(fn):
    try:
        fn()
    except DeviceFault as exc:
        return exc.kind
    return None

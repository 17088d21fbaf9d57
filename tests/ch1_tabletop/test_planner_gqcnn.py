"""The optional GQ-CNN quality: a checkpoint the test makes, loaded from a local file, ranks candidates as
its weights say; missing, garbled and mismatched files are refused with the file's name."""

import numpy as np
import pytest

from softlab.errors import SoftlabError
from softlab_plugins.grasp_planning.planner import plan
from softlab_plugins.grasp_planning.quality import Batch
from softlab_plugins.grasp_planning.sampler import prepare

from softlab_plugins.grasp_planning.synthetic import camera, render

torch = pytest.importorskip("torch")

from softlab_plugins.grasp_planning import gqcnn  # noqa: E402  (after torch is known to be there)

SMALL = gqcnn.GQCNNConfig(im_size=16, channels=4, fc=8, pose_fc=4, merge_fc=8, crop_width=0.08)
NORM = {"im_mean": 0.0, "im_std": 1.0, "pose_mean": 0.0, "pose_std": 1.0}


def _net(gain: float, *, image: bool = False):
    """A network whose success logit is ``gain`` × the grasp depth (pose stream only), or, with ``image``,
    ``gain`` × the sum of the crop's first conv response (a depth-only image stream)."""
    net = gqcnn.build_network(SMALL)
    with torch.no_grad():
        for p in net.parameters():
            p.zero_()
        net.pc1.weight[0, 0] = 1.0  # relu(z): depths are positive
        net.fc4.weight[0, SMALL.fc] = 1.0  # the merge passes the pose unit on
        net.fc5.weight[1, 0] = gain
        if image:
            net.fc5.weight[1, 0] = 0.0
            net.conv1_1.weight[0, 0, 3, 3] = 1.0  # passes the (positive) depth through
            net.conv1_2.weight[0, 0, 2, 2] = 1.0
            net.conv2_1.weight[0, 0, 1, 1] = 1.0
            net.conv2_2.weight[0, 0, 1, 1] = 1.0
            net.fc3.weight[0, : (SMALL.im_size // 2) ** 2] = 1.0 / (SMALL.im_size // 2) ** 2  # channel 0's mean
            net.fc4.weight[1, 0] = 1.0
            net.fc5.weight[1, 1] = gain
    return net


def _scene_and_batch():
    K, pose = camera()
    depth = render(K, pose, [{"kind": "box", "size": (0.2, 0.1, 0.04), "centre": (0.0, 0.0)}])
    scene = prepare(depth, K, pose)
    rng = np.random.default_rng(7)
    n = 12
    u = rng.uniform(30, 130, n)
    v = rng.uniform(20, 100, n)
    z = rng.uniform(0.50, 0.60, n)
    return scene, Batch(u, v, rng.uniform(0, np.pi, n), z, 0.12)


@pytest.mark.parametrize("gain", [-10.0, 10.0])
def test_a_self_made_checkpoint_ranks_candidates_by_its_weights(tmp_path, gain):
    path = gqcnn.save(tmp_path / "gq.pt", _net(gain), SMALL, NORM)
    q = gqcnn.GQCNNQuality.load(path)
    scene, batch = _scene_and_batch()
    scores = q(scene, batch)
    assert scores.shape == (len(batch),) and np.all((scores > 0) & (scores < 1))
    by_depth = np.argsort(batch.depth if gain > 0 else -batch.depth)
    assert np.array_equal(np.argsort(scores), by_depth)  # deeper grasps win when the gain is positive


def test_the_image_stream_is_read_from_the_crop(tmp_path):
    """Weights that score the crop's mean depth beyond 0.58 m (the normalisation's mean): a candidate on
    the box (0.56 m) scores below one on the table (0.60 m)."""
    norm = dict(NORM, im_mean=0.58, im_std=0.01)
    path = gqcnn.save(tmp_path / "gq.pt", _net(1.0, image=True), SMALL, norm)
    q = gqcnn.GQCNNQuality.load(path)
    scene, _ = _scene_and_batch()
    batch = Batch(np.array([79.5, 20.0]), np.array([59.5, 20.0]), np.zeros(2), np.array([0.56, 0.56]), 0.12)
    on_box, on_table = q(scene, batch)
    assert on_box == pytest.approx(0.5, abs=1e-6) and on_table > 0.8


def test_plan_with_a_gqcnn_is_seeded(tmp_path):
    q = gqcnn.GQCNNQuality.load(gqcnn.save(tmp_path / "gq.pt", _net(-10.0), SMALL, NORM))
    K, pose = camera()
    depth = render(K, pose, [{"kind": "box", "size": (0.2, 0.1, 0.04), "centre": (0.0, 0.0), "yaw": 0.3}])
    a = plan(depth, K, pose, width=0.13, rng=np.random.default_rng(1), quality=q)
    b = plan(depth, K, pose, width=0.13, rng=np.random.default_rng(1), quality=q)
    assert a.grasp is not None and np.array_equal(a.evaluated, b.evaluated)
    # the weights favour the shallowest jaw plane: no candidate scored has a higher one
    assert a.grasp.quality == pytest.approx(a.evaluated[:, 3].max())


def test_missing_garbled_and_mismatched_files_are_refused(tmp_path):
    with pytest.raises(SoftlabError, match="no such GQ-CNN weights file"):
        gqcnn.GQCNNQuality.load(tmp_path / "absent.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(np.random.default_rng(0).bytes(300))
    with pytest.raises(SoftlabError, match=r"junk\.pt: not a readable"):
        gqcnn.GQCNNQuality.load(junk)
    other = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(3)}, other)
    with pytest.raises(SoftlabError, match=r"other\.pt: not a 'softlab-gqcnn' checkpoint"):
        gqcnn.GQCNNQuality.load(other)
    wrong = tmp_path / "wrong.pt"
    gqcnn.save(wrong, gqcnn.build_network(SMALL), SMALL, NORM)
    ckpt = torch.load(wrong, weights_only=True)
    ckpt["config"]["channels"] = 5  # the weights are for 4
    torch.save(ckpt, wrong)
    with pytest.raises(SoftlabError, match=r"wrong\.pt: key 'state_dict' does not fit"):
        gqcnn.GQCNNQuality.load(wrong)
    ckpt["config"]["channels"] = 4
    ckpt["normalisation"]["im_std"] = float("nan")
    torch.save(ckpt, wrong)
    with pytest.raises(SoftlabError, match=r"normalisation\.im_std"):
        gqcnn.GQCNNQuality.load(wrong)
    ckpt["normalisation"]["im_std"] = 10**400  # an integer beyond a float
    torch.save(ckpt, wrong)
    with pytest.raises(SoftlabError, match=r"normalisation\.im_std"):
        gqcnn.GQCNNQuality.load(wrong)
    ckpt["normalisation"]["im_std"] = 1.0
    ckpt["config"]["crop_width"] = True
    torch.save(ckpt, wrong)
    with pytest.raises(SoftlabError, match=r"wrong\.pt: key 'config': .*crop_width"):
        gqcnn.GQCNNQuality.load(wrong)
    ckpt["config"]["crop_width"] = 0.08
    ckpt["state_dict"]["fc5.bias"] = torch.tensor([0.0, float("inf")])
    torch.save(ckpt, wrong)
    with pytest.raises(SoftlabError, match="non-finite"):
        gqcnn.GQCNNQuality.load(wrong)

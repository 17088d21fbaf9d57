"""An optional GQ-CNN grasp quality (Dex-Net 2.0's network shape) in torch, from a LOCAL weights file only.

Facts.md: pretrained weights are never fetched (labs run offline; Dex-Net's licence is non-commercial),
so nothing here downloads anything; a lab that has weights converts them to this file format and
passes its path. torch is imported when a network is built or a file read, never at import.

The network is Dex-Net 2.0's GQ-CNN layout, its widths configurable (the defaults are Dex-Net's):
an image stream (conv 7×7 → conv 5×5 → 2×2 max-pool → LRN → conv 3×3 → conv 3×3 → LRN → fc), a pose
stream (the grasp's depth z → fc), merged (fc) into two logits whose softmax's second entry is the
probability of success. The image is a square crop of the depth image centred on the grasp and
rotated so the jaw axis is horizontal, ``crop_width`` metres across at the grasp's depth, resampled to
``im_size`` pixels; image and depth are normalised by the means and deviations stored in the file.

File format (``torch.save`` of a dict, read with ``weights_only=True``): ``format`` = "softlab-gqcnn",
``version`` = 1, ``config`` (:class:`GQCNNConfig` fields), ``normalisation`` (im_mean, im_std,
pose_mean, pose_std) and ``state_dict``. :func:`save` writes one.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from softlab.errors import SoftlabError

FORMAT = "softlab-gqcnn"
VERSION = 1


def _finite(x) -> bool:
    """A real, finite number (not a bool; an integer beyond a float is not finite here)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return False
    try:
        return math.isfinite(float(x))
    except OverflowError:
        return False


@dataclass(frozen=True)
class GQCNNConfig:
    im_size: int = 32
    channels: int = 64
    fc: int = 1024
    pose_fc: int = 16
    merge_fc: int = 1024
    crop_width: float = 0.1  # m across at the grasp's depth

    def __post_init__(self):
        for k in ("im_size", "channels", "fc", "pose_fc", "merge_fc"):
            x = getattr(self, k)
            if not (isinstance(x, int) and not isinstance(x, bool) and 1 <= x <= 4096):
                raise SoftlabError(f"GQ-CNN config: {k} must be an integer in 1…4096, got {x!r}")
        if self.im_size < 4 or self.im_size % 2:
            raise SoftlabError(f"GQ-CNN config: im_size must be even and at least 4, got {self.im_size}")
        if not (_finite(self.crop_width) and 0.005 <= self.crop_width <= 1.0):
            raise SoftlabError(f"GQ-CNN config: crop_width must be in 0.005…1 m, got {self.crop_width!r}")


def build_network(cfg: GQCNNConfig):
    """The torch module (untrained) for ``cfg``."""
    import torch
    from torch import nn

    class GQCNN(nn.Module):
        def __init__(self):
            super().__init__()
            c = cfg.channels
            self.conv1_1 = nn.Conv2d(1, c, 7, padding=3)
            self.conv1_2 = nn.Conv2d(c, c, 5, padding=2)
            self.conv2_1 = nn.Conv2d(c, c, 3, padding=1)
            self.conv2_2 = nn.Conv2d(c, c, 3, padding=1)
            self.lrn = nn.LocalResponseNorm(5, alpha=2e-5 * 5, beta=0.75, k=1.0)
            self.fc3 = nn.Linear(c * (cfg.im_size // 2) ** 2, cfg.fc)
            self.pc1 = nn.Linear(1, cfg.pose_fc)
            self.fc4 = nn.Linear(cfg.fc + cfg.pose_fc, cfg.merge_fc)
            self.fc5 = nn.Linear(cfg.merge_fc, 2)

        def forward(self, im, pose):
            x = torch.relu(self.conv1_1(im))
            x = torch.relu(self.conv1_2(x))
            x = self.lrn(torch.max_pool2d(x, 2))
            x = torch.relu(self.conv2_1(x))
            x = self.lrn(torch.relu(self.conv2_2(x)))
            x = torch.relu(self.fc3(x.flatten(1)))
            p = torch.relu(self.pc1(pose))
            return self.fc5(torch.relu(self.fc4(torch.cat([x, p], dim=1))))

    return GQCNN()


def crops(depth: np.ndarray, K, u, v, angle, z, cfg: GQCNNConfig) -> np.ndarray:
    """(n, im_size, im_size) crops centred on the grasps, jaw axis along the crop's rows."""
    from scipy import ndimage

    u, v, angle, z = (np.atleast_1d(np.asarray(x, float)) for x in (u, v, angle, z))
    S = cfg.im_size
    side = cfg.crop_width * 0.5 * (K.fx + K.fy) / np.maximum(z, 1e-3)  # px across
    k = (np.arange(S) - (S - 1) / 2.0) / S
    ox = k[None, None, :] * side[:, None, None]  # along the jaw axis (crop columns)
    oy = k[None, :, None] * side[:, None, None]  # across it (crop rows)
    ca, sa = np.cos(angle)[:, None, None], np.sin(angle)[:, None, None]
    uu = u[:, None, None] + ox * ca - oy * sa
    vv = v[:, None, None] + ox * sa + oy * ca
    return ndimage.map_coordinates(depth, [vv.ravel(), uu.ravel()], order=1, mode="nearest").reshape(len(u), S, S)


class GQCNNQuality:
    """A quality function (see :mod:`.quality`) from a GQ-CNN; ``load(path)`` reads a weights file."""

    def __init__(self, net, cfg: GQCNNConfig, normalisation: dict, source: str = "<memory>"):
        self.net, self.cfg, self.norm, self.source = net.eval(), cfg, dict(normalisation), source

    @classmethod
    def load(cls, path) -> "GQCNNQuality":
        import torch

        path = Path(path)
        if not path.is_file():
            raise SoftlabError(f"{path}: no such GQ-CNN weights file",
                               hint="weights are read from a local file only; none is downloaded")
        try:
            ckpt = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as exc:  # a garbled file raises many kinds of errors (pickle, zip, EOF)
            raise SoftlabError(f"{path}: not a readable GQ-CNN weights file ({type(exc).__name__})",
                               hint=f"expected a torch.save of a '{FORMAT}' checkpoint") from None
        if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
            raise SoftlabError(f"{path}: not a '{FORMAT}' checkpoint (key 'format')")
        if ckpt.get("version") != VERSION:
            raise SoftlabError(f"{path}: checkpoint version {ckpt.get('version')!r}, expected {VERSION} (key 'version')")
        for key in ("config", "normalisation", "state_dict"):
            if not isinstance(ckpt.get(key), dict):
                raise SoftlabError(f"{path}: missing or malformed key '{key}'")
        try:
            cfg = GQCNNConfig(**ckpt["config"])
        except TypeError as exc:
            raise SoftlabError(f"{path}: key 'config': {exc}") from None
        except SoftlabError as exc:
            raise SoftlabError(f"{path}: key 'config': {exc.message}") from None
        norm = {}
        for k, positive in (("im_mean", False), ("im_std", True), ("pose_mean", False), ("pose_std", True)):
            x = ckpt["normalisation"].get(k)
            if not (_finite(x) and (x > 0 or not positive)):
                raise SoftlabError(f"{path}: key 'normalisation.{k}' must be a finite number"
                                   f"{' > 0' if positive else ''}, got {x!r}")
            norm[k] = float(x)
        net = build_network(cfg)
        try:
            net.load_state_dict(ckpt["state_dict"])
        except (RuntimeError, KeyError, TypeError) as exc:
            first = str(exc).strip().splitlines()[0][:200]
            raise SoftlabError(f"{path}: key 'state_dict' does not fit the network of its config ({first})") from None
        for name, p in net.state_dict().items():
            if not torch.all(torch.isfinite(p)):
                raise SoftlabError(f"{path}: key 'state_dict.{name}' has non-finite weights")
        return cls(net, cfg, norm, str(path))

    def predict(self, ims: np.ndarray, z: np.ndarray) -> np.ndarray:
        """P(success) of crops (n, S, S) at grasp depths z (n,)."""
        import torch

        n = self.norm
        im = (np.asarray(ims, np.float32) - n["im_mean"]) / n["im_std"]
        pose = (np.asarray(z, np.float32).reshape(-1, 1) - n["pose_mean"]) / n["pose_std"]
        with torch.no_grad():
            logits = self.net(torch.from_numpy(im[:, None]), torch.from_numpy(pose))
            return torch.softmax(logits, dim=1)[:, 1].double().numpy()

    def __call__(self, scene, batch, rng=None) -> np.ndarray:
        if len(batch) == 0:
            return np.zeros(0)
        ims = crops(scene.depth, scene.K, batch.u, batch.v, batch.angle, batch.depth, self.cfg)
        return self.predict(ims, batch.depth)


def save(path, net, cfg: GQCNNConfig, normalisation: dict) -> Path:
    """Write a weights file :meth:`GQCNNQuality.load` reads."""
    import torch

    path = Path(path)
    torch.save({"format": FORMAT, "version": VERSION, "config": asdict(cfg),
                "normalisation": {k: float(v) for k, v in normalisation.items()},
                "state_dict": net.state_dict()}, path)
    return path

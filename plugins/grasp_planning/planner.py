"""The cross-entropy-method (CEM) parallel-jaw grasp planner of Dex-Net 2.0 on a depth image (thesis §1.2.1).

As the thesis describes Fig. 1.7: antipodal candidates are sampled from the depth image
(:mod:`.sampler`), each is scored by a robust quality (:mod:`.quality` by default, or a GQ-CNN,
:mod:`.gqcnn`), the best ("elite") fraction is fitted with a Gaussian mixture (:mod:`.gmm`), new
candidates are drawn from it, and after a fixed number of iterations the most robust grasp is
returned with its centre o_NN and direction v_NN, plus the "actual width" of §1.2.1
(:func:`.align.actual_width`). Defaults (:class:`PlannerConfig`) are facts.md's Dex-Net 2.0 numbers:
250 seeds, 50 mixture samples per iteration, 3 iterations, elite fraction 0.25, max(⌈0.4·n_elite⌉, 1)
components, covariance regularisation 0.01, μ = 0.8, gradient threshold 0.0025.

Where softlab differs (stated, not hidden): a candidate's centre is moved to the midpoint of its two
contacts before it is scored (the jaws of a parallel gripper centre the object as they close, and
o_NN then lies on the object); candidates are mixed in (u, v, ρ cos 2θ, ρ sin 2θ), ρ the jaw's half
opening in pixels, since a jaw angle is defined modulo π; the best grasp over all iterations is
returned (Dex-Net returns the best of the last); equal qualities (the analytic quality is a fraction of
noisy copies, so ties are common) are ordered by how well the contact normals line up with the jaw axis.

A candidate whose jaws find no object between them, or whose tip starts on it, scores 0 whatever the
quality function says (:func:`.sampler.close_jaws` decides, before the quality is asked).

``plan`` returns a :class:`PlanResult` (the grasp or the reason there is none); ``plan_grasp`` the grasp
or ``None``, ``why_no_grasp`` the reason.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Callable

import numpy as np

from softlab.errors import SoftlabError

from . import gmm
from .align import actual_width, object_line
from .camera import Grasp2D, Intrinsics, PlannedGrasp
from .quality import AnalyticQuality, Batch
from .sampler import DepthScene, antipodal_pairs, close_jaws, pair_grasps, prepare

#: the jaw width Dex-Net 2.0 plans for (m); a soft hand's comes from its closure's aperture
DEXNET_JAW_WIDTH = 0.05


@dataclass(frozen=True)
class PlannerConfig:
    """The planner's parameters (facts.md's Dex-Net 2.0 CEM and sampler numbers; the rest softlab's)."""

    n_seed: int = 250
    n_gmm_samples: int = 50
    n_iters: int = 3
    elite_frac: float = 0.25
    gmm_component_frac: float = 0.4
    gmm_reg_covar: float = 0.01
    friction: float = 0.8
    depth_grad_thresh: float = 0.0025
    depth_sigma_px: float = 1.0  # Gaussian smoothing before the gradients
    max_edge_pixels: int = 1500
    min_object_height: float = 0.005  # m above the table: an object pixel
    depth_offset: float = 0.015  # jaw plane below the highest point between the tips (m)
    clearance: float = 0.005  # jaw plane above the surface under the tips (m)
    actual_width_eps: float = 0.05  # ε of §1.2.1 when the hand's is not known (m)
    mc_samples: int = 16
    sigma_xy: float = 0.0025
    sigma_angle_deg: float = 5.0
    sigma_depth: float = 0.0025

    def __post_init__(self):
        ints = {"n_seed": (1, 100000), "n_gmm_samples": (1, 100000), "n_iters": (0, 100),
                "max_edge_pixels": (2, 20000), "mc_samples": (1, 1000)}
        for k, (lo, hi) in ints.items():
            x = getattr(self, k)
            if not (isinstance(x, int) and not isinstance(x, bool) and lo <= x <= hi):
                raise SoftlabError(f"planner config: {k} must be an integer in {lo}…{hi}, got {x!r}")
        floats = {"elite_frac": (1e-6, 1.0), "gmm_component_frac": (1e-6, 1.0), "gmm_reg_covar": (1e-9, 1e4),
                  "friction": (0.0, 10.0), "depth_grad_thresh": (1e-6, 1.0), "depth_sigma_px": (0.0, 20.0),
                  "min_object_height": (0.0, 1.0), "depth_offset": (0.0, 0.5), "clearance": (0.0, 0.5),
                  "actual_width_eps": (1e-4, 1.0), "sigma_xy": (0.0, 0.1), "sigma_angle_deg": (0.0, 90.0),
                  "sigma_depth": (0.0, 0.1)}
        for k, (lo, hi) in floats.items():
            x = getattr(self, k)
            if not (isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and lo <= x <= hi):
                raise SoftlabError(f"planner config: {k} must be a finite number in {lo}…{hi}, got {x!r}")

    @classmethod
    def from_dict(cls, d: dict | None) -> "PlannerConfig":
        d = dict(d or {})
        unknown = set(d) - set(cls.__dataclass_fields__)
        if unknown:
            raise SoftlabError(f"planner config: unknown key(s) {', '.join(sorted(unknown))}",
                               hint=f"known: {', '.join(cls.__dataclass_fields__)}")
        return cls(**d)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class PlanResult:
    """What :func:`plan` found: the grasp (or None and why), and every scored candidate."""

    grasp: PlannedGrasp | None
    reason: str | None = None
    scene: DepthScene | None = None
    evaluated: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))  # u, v, angle, quality, iteration
    seconds: float = 0.0


def _check_width(width) -> float:
    try:
        w = float(width)
    except (TypeError, ValueError):
        raise SoftlabError(f"plan_grasp: width must be a number (m), got {width!r}") from None
    if not (math.isfinite(w) and 0.005 <= w <= 0.5):
        raise SoftlabError(f"plan_grasp: jaw width must be in 0.005…0.5 m, got {width!r}",
                           hint="the width is the closure's aperture in metres, e.g. 0.12")
    return w


@dataclass
class _Scored:
    u: np.ndarray
    v: np.ndarray
    angle: np.ndarray
    z: np.ndarray
    q: np.ndarray
    align: np.ndarray  # the smaller cosine between a contact normal and its jaw: the tie-break
    contact_width: np.ndarray
    s: np.ndarray  # (n, 2) contacts along the line from the (snapped) centre, px


def _score(scene: DepthScene, u, v, angle, width: float, cfg: PlannerConfig, quality, rng) -> _Scored:
    """Close the jaws once without noise (snapping each centre to its contacts' midpoint), then score."""
    h, w = scene.depth.shape
    u = np.clip(np.asarray(u, float), 0, w - 1)
    v = np.clip(np.asarray(v, float), 0, h - 1)
    angle = np.mod(np.asarray(angle, float), np.pi)
    j = close_jaws(scene, u, v, angle, width=width, depth_offset=cfg.depth_offset, clearance=cfg.clearance)
    mid = np.where(j.ok, 0.5 * (j.s1 + j.s2), 0.0)
    us, vs = u + mid * np.cos(angle), v + mid * np.sin(angle)
    batch = Batch(us, vs, angle, j.z, width, cfg.depth_offset, cfg.clearance)
    q = np.where(j.ok, np.clip(np.asarray(quality(scene, batch, rng), float), 0.0, 1.0), 0.0)
    if q.shape != (len(u),) or not np.all(np.isfinite(q)):
        raise SoftlabError("grasp quality function returned a wrong shape or non-finite values")
    align_cos = np.where(j.ok, np.minimum(j.cos1, j.cos2), -1.0)
    return _Scored(us, vs, angle, j.z, q, align_cos, j.width,
                   np.stack([j.s1 - mid, j.s2 - mid], axis=-1))


def _ranked(q: np.ndarray, align: np.ndarray) -> np.ndarray:
    """Indices from best to worst: by quality, then by the normals' alignment, then by order."""
    return np.lexsort((np.arange(len(q)), -align, -q))


def _features(sc: _Scored, idx: np.ndarray, rho: float) -> np.ndarray:
    a = 2 * sc.angle[idx]
    return np.stack([sc.u[idx], sc.v[idx], rho * np.cos(a), rho * np.sin(a)], axis=-1)


def plan(depth, K: Intrinsics, camera_pose, *, width: float, rng: np.random.Generator,
         config: PlannerConfig | dict | None = None, quality: Callable | None = None) -> PlanResult:
    """Plan a top-down parallel-jaw grasp of jaw opening ``width`` (m) on ``depth`` (see the module docstring)."""
    t0 = time.perf_counter()
    cfg = config if isinstance(config, PlannerConfig) else PlannerConfig.from_dict(config)
    width = _check_width(width)
    if not isinstance(rng, np.random.Generator):
        raise SoftlabError("plan_grasp: rng must be a numpy Generator (np.random.default_rng(seed))")
    scene = prepare(depth, K, camera_pose, sigma=cfg.depth_sigma_px, min_height=cfg.min_object_height)
    quality = quality or AnalyticQuality(cfg.friction, cfg.mc_samples, cfg.sigma_xy, cfg.sigma_angle_deg,
                                         cfg.sigma_depth)

    def none(reason: str) -> PlanResult:
        return PlanResult(None, reason, scene, seconds=time.perf_counter() - t0)

    if not scene.valid.any():
        return none("the depth image has no returns (every pixel is 0)")
    if not scene.objects.any():
        top = float(scene.height[scene.valid].max())
        return none(f"nothing stands more than {cfg.min_object_height * 1000:.0f} mm above the table (the highest "
                    f"point is {top * 1000:.0f} mm; is the camera pose right?)")
    p1, p2 = antipodal_pairs(scene, width=width, friction=cfg.friction, grad_thresh=cfg.depth_grad_thresh,
                             max_edge_pixels=cfg.max_edge_pixels, rng=rng)
    if len(p1) == 0:
        return none(f"no antipodal pair of edge pixels fits the jaw width of {width * 1000:.0f} mm")
    pick = rng.choice(len(p1), size=min(cfg.n_seed, len(p1)), replace=False)
    u, v, a = pair_grasps(p1[pick], p2[pick])
    current = _score(scene, u, v, a, width, cfg, quality, rng)
    rounds = [(current, 0)]
    z_ref = float(np.median(scene.depth[scene.objects]))
    rho = 0.5 * width * 0.5 * (K.fx + K.fy) / z_ref
    for it in range(1, cfg.n_iters + 1):
        n_elite = max(int(math.ceil(cfg.elite_frac * len(current.q))), 1)
        elite = _ranked(current.q, current.align)[:n_elite]
        k = max(int(math.ceil(cfg.gmm_component_frac * n_elite)), 1)
        mix = gmm.fit(_features(current, elite, rho), k, rng, reg_covar=cfg.gmm_reg_covar)
        X = mix.sample(cfg.n_gmm_samples, rng)
        ang = 0.5 * np.arctan2(X[:, 3], X[:, 2])
        current = _score(scene, X[:, 0], X[:, 1], ang, width, cfg, quality, rng)
        rounds.append((current, it))
    ev = np.concatenate([np.stack([r.u, r.v, r.angle, r.q, np.full(len(r.q), it)], axis=-1) for r, it in rounds])
    b = int(_ranked(np.concatenate([r.q for r, _ in rounds]), np.concatenate([r.align for r, _ in rounds]))[0])
    offsets = np.cumsum([0] + [len(r.q) for r, _ in rounds])
    r_i = int(np.searchsorted(offsets, b, side="right") - 1)
    best, i = rounds[r_i][0], b - offsets[r_i]
    if best.q[i] <= 0:
        return PlanResult(None, "no candidate is in force closure under the pose and depth noise", scene, ev,
                          time.perf_counter() - t0)
    g = _planned(scene, best, i, width, cfg, len(ev))
    g.info["iteration"] = int(rounds[r_i][1])
    g.info["seconds"] = time.perf_counter() - t0
    return PlanResult(g, None, scene, ev, g.info["seconds"])


def _planned(scene: DepthScene, sc: _Scored, i: int, width: float, cfg: PlannerConfig, n_eval: int) -> PlannedGrasp:
    u, v, ang, z = float(sc.u[i]), float(sc.v[i]), float(sc.angle[i]), float(sc.z[i])
    K = scene.K
    c_cam = K.deproject(u, v, z)
    d_cam = K.deproject(u + math.cos(ang), v + math.sin(ang), z) - c_cam
    centre = scene.to_world(c_cam)
    d_w = scene.pose[:3, :3] @ d_cam
    horiz = np.array([d_w[0], d_w[1], 0.0])
    if np.linalg.norm(horiz) < 1e-9:
        raise SoftlabError("the camera looks along the table: a top-down grasp axis is undefined")
    axis = horiz / np.linalg.norm(horiz)
    t, zl = object_line(scene, u, v, ang, z, axis_world=axis, centre_world=centre)
    pad = 0.5 * z / (0.5 * (K.fx + K.fy))  # half a pixel: see align.actual_width
    w_actual = actual_width(t, zl, z, cfg.actual_width_eps, pad)
    info = {
        "contacts_px": [[u + s * math.cos(ang), v + s * math.sin(ang)] for s in sc.s[i]],
        "contact_width": float(sc.contact_width[i]),
        "jaw_width": width,
        "line_t": t, "line_z": zl, "line_pad_m": pad,
        "actual_width_eps": cfg.actual_width_eps,
    }
    if w_actual is None:
        w_actual = float(sc.contact_width[i])
        info["actual_width_fallback"] = "no object points on both sides of the centre: the contacts' distance"
    grasp = Grasp2D(u, v, ang, z, width, float(sc.q[i]))
    return PlannedGrasp(grasp, centre, axis, np.array([0.0, 0.0, -1.0]), float(w_actual), float(sc.q[i]),
                        n_eval, info)


def plan_grasp(depth, K: Intrinsics, camera_pose, *, width: float, rng: np.random.Generator,
               config: PlannerConfig | dict | None = None, quality: Callable | None = None) -> PlannedGrasp | None:
    """The planned grasp in the world frame, or None when there is none (:func:`why_no_grasp` says why)."""
    return plan(depth, K, camera_pose, width=width, rng=rng, config=config, quality=quality).grasp


def why_no_grasp(depth, K: Intrinsics, camera_pose, *, width: float, rng: np.random.Generator,
                 config: PlannerConfig | dict | None = None, quality: Callable | None = None) -> str | None:
    """Why :func:`plan_grasp` finds no grasp here (None when it finds one)."""
    return plan(depth, K, camera_pose, width=width, rng=rng, config=config, quality=quality).reason


def top_down_pose(height: float) -> np.ndarray:
    """The world-from-camera pose of a camera ``height`` m above the table origin looking straight down
    (camera x along world x, camera y along world −y)."""
    if not (math.isfinite(height) and 0.05 <= height <= 5.0):
        raise SoftlabError(f"camera height must be in 0.05…5 m, got {height!r}")
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[2, 3] = height
    return T


def to_dict(g: PlannedGrasp) -> dict:
    """A JSON-able summary of a planned grasp (metres, radians; world frame)."""
    return {
        "center": [float(x) for x in g.center], "axis": [float(x) for x in g.axis],
        "approach": [float(x) for x in g.approach], "actual_width": g.width, "quality": g.quality,
        "candidates": g.candidates,
        "image": {"u": g.grasp.u, "v": g.grasp.v, "angle": g.grasp.angle, "depth": g.grasp.depth,
                  "jaw_width": g.grasp.width},
        "contacts_px": g.info.get("contacts_px"), "contact_width": g.info.get("contact_width"),
    }

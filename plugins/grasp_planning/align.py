"""From a planned parallel-jaw grasp to a soft hand's wrist pose (thesis §1.2.1–1.2.3): the actual width,
the closure selection, and the CS-alignment (or the S-alignment baseline).

**Actual width** (§1.2.1): the object's pixels V (the connected object region under the grasp, from
the planner's height mask) that lie on the grasp line through o_NN along v_NN (walked in half-pixel steps)
and satisfy |z − z_G| < ε (camera depth z, z_G the grasp's) form C; of the points of C on both sides
of the centre, the two farthest apart give the width. ε is "the largest projection on the vertical
direction of the distance between the fingers and the palm during the closing motion": softlab takes
the largest |z| of any reference point over the closure's simulated motion in the wrist frame (the palm
approximated by the wrist frame's xy plane; z out of the back of the hand, vertical when the hand is
palm down). Half a pixel is added to the extent of the samples (a half-pixel step that reads its nearest pixel
falls short of the object's pixel edges by half a pixel on average).

**Closure selection** (§1.2.2): with ``closure=None`` the closure comes from the hand's simulated
library (``closure_signature.library.select_closure``, rule ``size`` by default), the object's size being
its actual width measured with the largest ε of the hand's closures.

**Alignment** (§1.2.3): the hand starts palm down with its wrist frame (x towards the middle finger, z
out of the back of the hand) along the world axes, so the closure's CS is in world coordinates;
``cs_alignment`` / ``s_alignment`` of the existing library give T and the wrist pose is T applied to that
start. Quaternions are w x y z.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from softlab.errors import SoftlabError, did_you_mean

from .camera import PlannedGrasp

ALIGNMENTS = ("cs", "s")


def object_line(scene, u: float, v: float, angle: float, z_g: float, *, axis_world: np.ndarray,
                centre_world: np.ndarray, step: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """The object points on the grasp line: positions along the world axis from the centre (m) and
    their camera depths (m), for the object region under the grasp. The line is walked across the whole
    image in ``step``-pixel steps (a thin wall crossed at a slant still shows on it); each step reads its
    nearest pixel."""
    from scipy import ndimage

    labels, _ = ndimage.label(scene.objects, structure=np.ones((3, 3), bool))
    h, w = labels.shape
    reach = math.hypot(h, w)
    s = np.arange(-reach, reach + step, step)
    uu, vv = u + s * math.cos(angle), v + s * math.sin(angle)
    iu, iv = np.rint(uu).astype(int), np.rint(vv).astype(int)
    inside = (iu >= 0) & (iu < w) & (iv >= 0) & (iv < h)
    s, uu, vv, iu, iv = s[inside], uu[inside], vv[inside], iu[inside], iv[inside]
    lab = labels[iv, iu]
    on = np.nonzero(lab > 0)[0]
    if len(on) == 0:
        return np.zeros(0), np.zeros(0)
    label = lab[on[np.argmin(np.abs(s[on]))]]  # the region at (or nearest to) the centre along the line
    sel = lab == label
    z = scene.depth[iv[sel], iu[sel]]
    p = scene.K.deproject(uu[sel], vv[sel], z)
    t = (scene.to_world(p) - np.asarray(centre_world, float)) @ np.asarray(axis_world, float)
    return t, p[:, 2]


def actual_width(t: np.ndarray, z: np.ndarray, z_g: float, eps: float, pad: float) -> float | None:
    """The §1.2.1 estimate from the line's points (see the module docstring); None without points on both
    sides of the centre."""
    t, z = np.asarray(t, float), np.asarray(z, float)
    c = t[np.abs(z - z_g) < eps]
    if not (np.any(c > 0) and np.any(c < 0)):
        return None
    return float(c.max() - c.min() + pad)


def planned_actual_width(planned: PlannedGrasp, eps: float) -> float:
    """The actual width of a planned grasp for the hand's ε (m), from the line the planner recorded."""
    info = planned.info
    if "line_t" not in info:
        return planned.width
    w = actual_width(info["line_t"], info["line_z"], planned.grasp.depth, eps, info.get("line_pad_m", 0.0))
    return planned.width if w is None else w


@functools.lru_cache(maxsize=8)
def hand_closures(hand: str, side: str | None = None) -> tuple:
    """((Closure, ε), ...) of a hand model, from its simulated free-space closures (cached per process)."""
    from softlab_plugins.methods.closure_signature.library import Closure
    from softlab_plugins.methods.closure_signature.simulate import closures, simulate_closure

    out = []
    for name, spec in closures(hand).items():
        r = simulate_closure(hand, name, side)
        c = Closure.from_trajectories(hand, name, spec["kind"], r.cs, r.trajectories)
        out.append((c, float(np.abs(r.trajectories[..., 2]).max())))
    return tuple(out)


def quat_wxyz(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w x y z, w ≥ 0) of a rotation matrix."""
    from scipy.spatial.transform import Rotation

    q = Rotation.from_matrix(np.asarray(R, float)).as_quat()  # x y z w
    q = np.r_[q[3], q[:3]]
    return q if q[0] >= 0 else -q


def wrist_pose_for(planned: PlannedGrasp, hand: str, side: str | None = None, closure=None,
                   alignment: str = "cs", *, rule: str = "size", feasible=None, library=None
                   ) -> tuple[np.ndarray, np.ndarray, dict]:
    """The wrist pose (pos (3), quat w x y z (4)) in the world aligning ``hand``'s closure with the grasp.

    ``closure``: a closure name, a ``Closure``, or None (selected by the actual width, see the module
    docstring). ``alignment``: ``"cs"`` (CS-alignment) or ``"s"`` (S-alignment: the middle finger along
    the grasp axis). ``feasible(T)`` may refuse CS-alignment candidates (arm reach, the table).
    ``library``: ((Closure, ε), ...) instead of the hand's simulated one.
    """
    from softlab_plugins.methods.closure_signature.alignment import cs_alignment, s_alignment
    from softlab_plugins.methods.closure_signature.library import Closure, select_closure

    if alignment not in ALIGNMENTS:
        raise SoftlabError(f"unknown alignment '{alignment}'", hint=did_you_mean(alignment, ALIGNMENTS))
    lib = tuple(library) if library is not None else hand_closures(hand, side)
    eps_of = {c.name: e for c, e in lib}
    warnings: list[str] = []
    if isinstance(closure, Closure):
        chosen = closure
    elif isinstance(closure, str):
        match = [c for c, _ in lib if c.name == closure]
        if not match:
            raise SoftlabError(f"{hand} has no closure '{closure}'", hint=did_you_mean(closure, list(eps_of)))
        chosen = match[0]
    elif closure is None:
        size = planned_actual_width(planned, max(eps_of.values()))
        chosen, warnings = select_closure([c for c, _ in lib], size, rule=rule)
    else:
        raise SoftlabError(f"closure must be a name, a Closure or None, got {type(closure).__name__}")
    eps = eps_of.get(chosen.name, planned.info.get("actual_width_eps", 0.05))
    width = planned_actual_width(planned, eps)
    v_nn, o_nn = np.asarray(planned.axis, float), np.asarray(planned.center, float)
    if alignment == "cs":
        al = cs_alignment(chosen.v_cs, chosen.o_h, v_nn, o_nn, feasible=feasible)
    else:
        al = s_alignment(np.array([1.0, 0.0, 0.0]), chosen.o_h, v_nn, o_nn)
    pos = al.T[:3, 3].copy()
    quat = quat_wxyz(al.R)
    info = {
        "closure": chosen.name, "kind": chosen.kind, "aperture": chosen.aperture, "actual_width": width,
        "epsilon": eps, "alignment": al.to_dict(), "v_cs_world": (al.R @ chosen.v_cs).tolist(),
        "o_h_world": (al.R @ chosen.o_h + pos).tolist(), "warnings": warnings,
    }
    if width > chosen.aperture:
        info["warnings"].append(f"the object's actual width {width * 1000:.0f} mm exceeds the closure's "
                                f"aperture {chosen.aperture * 1000:.0f} mm")
    return pos, quat, info

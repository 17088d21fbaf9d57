"""What ``softlab cs plan-grasp`` does: read a depth image and a camera, plan, align a hand, report.

The command itself (in ``closure_signature/cli.py``, the ``cs`` group) only parses options; the files
are checked here, at the boundary: a depth file must be a ``.npy`` 2-D array of finite, non-negative
metres (0 = no return), an intrinsics file a JSON object with finite fx, fy, cx, cy (and optionally
width, height and a 4×4 ``camera_pose``); every refusal names the file (and key).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from softlab.errors import Location, SoftlabError

from .camera import Intrinsics, check_depth

MAX_DEPTH = 20.0  # m: larger values are millimetres or a wrong file, not a tabletop
MAX_SIDE = 8192  # pixels, as Intrinsics


def _npy_header(f, path: Path):
    """(shape, dtype) from a .npy header, read before any data (a header may claim any size)."""
    from numpy.lib import format as npy

    try:
        f.seek(0)
        version = npy.read_magic(f)
        if version == (1, 0):
            shape, _, dtype = npy.read_array_header_1_0(f)
        elif version == (2, 0):
            shape, _, dtype = npy.read_array_header_2_0(f)
        else:
            raise SoftlabError(f"{path}: .npy format version {version} is not read here (1.0 or 2.0)",
                               hint="save the depth image with numpy.save")
    except SoftlabError:
        raise
    except Exception as exc:  # a damaged header: numpy raises ValueError, tokenize errors, SyntaxError...
        raise SoftlabError(f"{path}: not a .npy array file (damaged header: {type(exc).__name__})",
                           hint="save the depth image with numpy.save, in metres") from None
    return tuple(shape), np.dtype(dtype)


def load_depth(path: Path) -> np.ndarray:
    """A depth image (float32 metres) from a .npy file, refused with a message naming the file."""
    path = Path(path)
    if not path.is_file():
        raise SoftlabError(f"{path}: no such depth file")
    with open(path, "rb") as f:
        magic = f.read(6)
        if magic[:2] == b"PK":
            raise SoftlabError(f"{path}: an .npz archive, not a .npy array", hint="save one array with numpy.save")
        if magic != b"\x93NUMPY":
            raise SoftlabError(f"{path}: not a .npy array file (no NumPy header)",
                               hint="save the depth image with numpy.save, in metres")
        shape, dtype = _npy_header(f, path)
    if dtype.kind not in "fiu":
        raise SoftlabError(f"{path}: expected numbers, the header says dtype {dtype}")
    if len(shape) != 2 or not all(2 <= n <= MAX_SIDE for n in shape):
        raise SoftlabError(f"{path}: expected a 2-D array of 2…{MAX_SIDE} pixels a side, the header says shape {shape}")
    try:
        arr = np.load(path, allow_pickle=False)
    except Exception as exc:  # a damaged body: numpy raises ValueError, EOFError, OSError...
        raise SoftlabError(f"{path}: a damaged .npy file ({type(exc).__name__}: {str(exc)[:100]})",
                           hint="save the depth image again with numpy.save") from None
    d = check_depth(arr, what=str(path))
    if d.max() > MAX_DEPTH:
        raise SoftlabError(f"{path}: depths up to {float(d.max()):g}: expected metres (at most {MAX_DEPTH:g})",
                           hint="divide millimetres by 1000")
    return d


def _number(obj: dict, key: str, path: Path, *, positive: bool = False) -> float:
    x = obj.get(key)
    try:
        v = float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else math.nan
    except OverflowError:  # an integer beyond a float
        v = math.nan
    if not math.isfinite(v) or (positive and v <= 0):
        raise SoftlabError(f"'{key}' must be a finite{' positive' if positive else ''} number, got {x!r}",
                           where=Location(str(path), path=(key,)))
    return v


def load_intrinsics(path: Path, shape: tuple[int, int]) -> tuple[Intrinsics, np.ndarray | None]:
    """(Intrinsics, camera_pose or None) from a JSON file; ``shape`` is the depth image's (h, w)."""
    path = Path(path)
    if not path.is_file():
        raise SoftlabError(f"{path}: no such intrinsics file")
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        line = getattr(exc, "lineno", None)
        raise SoftlabError(f"not JSON ({getattr(exc, 'msg', type(exc).__name__)})", where=Location(str(path), line),
                           hint='e.g. {"fx": 145, "fy": 145, "cx": 79.5, "cy": 59.5}') from None
    if not isinstance(obj, dict):
        raise SoftlabError("expected a JSON object with fx, fy, cx, cy", where=Location(str(path)))
    known = {"fx", "fy", "cx", "cy", "width", "height", "camera_pose"}
    unknown = sorted(set(obj) - known)
    if unknown:
        raise SoftlabError(f"unknown key '{unknown[0]}'", where=Location(str(path), path=(unknown[0],)),
                           hint=f"known: {', '.join(sorted(known))}")
    h, w = shape
    for key, n in (("width", w), ("height", h)):
        if key in obj and obj[key] != n:
            raise SoftlabError(f"'{key}' is {obj[key]!r} but the depth image has {n}",
                               where=Location(str(path), path=(key,)))
    vals = {k: _number(obj, k, path, positive=k in ("fx", "fy")) for k in ("fx", "fy", "cx", "cy")}
    try:
        K = Intrinsics(w, h, **vals)
    except SoftlabError as exc:
        raise SoftlabError(exc.message, where=Location(str(path))) from None
    pose = None
    if "camera_pose" in obj:
        from .sampler import check_pose

        try:
            pose = check_pose(np.asarray(obj["camera_pose"], dtype=float))
        except (TypeError, ValueError, OverflowError):
            raise SoftlabError("'camera_pose' must be a 4×4 list of numbers",
                               where=Location(str(path), path=("camera_pose",))) from None
        except SoftlabError as exc:
            raise SoftlabError(exc.message, where=Location(str(path), path=("camera_pose",))) from None
    return K, pose


def _check_range(name: str, x: float, lo: float, hi: float, unit: str) -> float:
    if not (math.isfinite(x) and lo <= x <= hi):
        raise SoftlabError(f"{name} must be in {lo:g}…{hi:g} {unit}, got {x!r}")
    return x


def plan_and_align(depth_path: Path, *, hand: str, side: str | None, alignment: str, closure: str | None,
                   width_mm: float | None, camera_height: float, fovy: float, intrinsics: Path | None,
                   seed: int, gqcnn: Path | None):
    """Plan on the file and align the hand: (a JSON-able report in metres, radians and the world frame,
    the PlanResult, the intrinsics, the camera pose, the depth image)."""
    from .align import ALIGNMENTS, hand_closures, wrist_pose_for
    from .planner import plan, to_dict, top_down_pose

    if alignment not in ALIGNMENTS:
        raise SoftlabError(f"--alignment must be cs or s, got '{alignment}'")
    if not 0 <= seed < 2**63:
        raise SoftlabError(f"--seed must be a non-negative integer, got {seed}")
    depth = load_depth(depth_path)
    _check_range("--camera-height", camera_height, 0.05, 5.0, "m")
    pose = top_down_pose(camera_height)
    if intrinsics is not None:
        K, given = load_intrinsics(intrinsics, depth.shape)
        pose = pose if given is None else given
    else:
        _check_range("--fovy", fovy, 1.0, 170.0, "deg")
        K = Intrinsics.from_fov(depth.shape[1], depth.shape[0], fovy)
    lib = hand_closures(hand, side)
    names = [c.name for c, _ in lib]
    if closure is not None and closure not in names:
        from softlab.errors import did_you_mean

        raise SoftlabError(f"{hand} has no closure '{closure}'", hint=did_you_mean(closure, names))
    if width_mm is not None:
        width = _check_range("--width", width_mm, 5.0, 500.0, "mm") / 1000.0
    elif closure is not None:
        width = next(c.aperture for c, _ in lib if c.name == closure)
    else:
        width = max(c.aperture for c, _ in lib)  # any closure's object fits; the closure is chosen after
    quality = None
    if gqcnn is not None:
        from .gqcnn import GQCNNQuality

        quality = GQCNNQuality.load(gqcnn)
    r = plan(depth, K, pose, width=width, rng=np.random.default_rng(seed), quality=quality)
    out = {"file": str(depth_path), "image": list(depth.shape), "jaw_width": width, "seed": seed,
           "quality_function": "gqcnn" if gqcnn else "analytic", "seconds": r.seconds,
           "evaluated": int(len(r.evaluated)), "intrinsics": K.matrix().tolist(), "camera_pose": pose.tolist()}
    if r.grasp is None:
        out.update({"grasp": None, "reason": r.reason})
        return out, r, K, pose, depth
    pos, quat, info = wrist_pose_for(r.grasp, hand, side, closure, alignment)
    out["grasp"] = to_dict(r.grasp)
    out["hand"] = {"hand": hand, "side": side, "alignment": alignment, "wrist_pos": pos.tolist(),
                   "wrist_quat_wxyz": quat.tolist(), **info}
    return out, r, K, pose, depth


def describe(out: dict) -> str:
    """The text report of :func:`plan_and_align`'s result (mm and degrees)."""
    h, w = out["image"]
    head = (f"{out['file']}: {w}×{h} depth image, jaw opening {out['jaw_width'] * 1000:.0f} mm, "
            f"{out['evaluated']} candidates scored ({out['quality_function']}) in {out['seconds'] * 1000:.0f} ms")
    if out["grasp"] is None:
        return head + f"\n  no grasp: {out['reason']}"
    g, hd = out["grasp"], out["hand"]
    mm = lambda v: "[" + ", ".join(f"{x * 1000:.1f}" for x in v) + "]"  # noqa: E731
    al = hd["alignment"]
    lines = [
        head,
        f"  centre o_NN  {mm(g['center'])} mm (world: table top z = 0)",
        f"  axis v_NN    [{g['axis'][0]:.3f}, {g['axis'][1]:.3f}, 0] "
        f"({math.degrees(math.atan2(g['axis'][1], g['axis'][0])):.1f} deg from world x)",
        f"  quality      {g['quality']:.2f}",
        f"  actual width {hd['actual_width'] * 1000:.0f} mm (eps {hd['epsilon'] * 1000:.0f} mm; contacts "
        f"{g['contact_width'] * 1000:.0f} mm apart at the jaw plane)",
        f"  closure      {hd['closure']} ({hd['kind']}, aperture {hd['aperture'] * 1000:.0f} mm)",
        f"  {'CS' if hd['alignment']['method'] == 'cs' else 'S'}-alignment alpha {al['alpha_deg']:.1f} deg, "
        f"theta {al['theta_deg']:.1f} deg{' (alpha given up)' if al['alpha_dropped'] else ''}",
        f"  wrist        {mm(hd['wrist_pos'])} mm, quat (w x y z) "
        f"[{', '.join(f'{x:.4f}' for x in hd['wrist_quat_wxyz'])}]",
    ]
    lines += [f"  warning: {x}" for x in hd["warnings"]]
    return "\n".join(lines)

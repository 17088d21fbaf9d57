"""Serial-arm kinematics from softlab's data files (``devices/arms/*.yaml``): FK, Jacobian, IK, reachability.

A data file lists the arm's bodies from the base: each body's pose relative
to its parent (``pos`` m, ``quat`` w x y z) and a revolute joint about the
body's local z, with its limits; then the flange and the home configuration.
:func:`load_spec` reads and checks it (every number finite, limits ordered,
home inside them; a bad file is one SoftlabError naming file, line and key).

:class:`Chain` is one arm placed in the world: ``base`` (world-from-base,
4x4, the rig's ``base_pos``/``base_yaw``) and ``tool`` (flange-from-wrist,
the hand mount), so every pose it takes or gives is the *wrist* in the world
frame. For one configuration everything is numpy (a 1 kHz loop needs tens of
µs, not pytorch-kinematics' ~0.3 ms per call); :meth:`Chain.fk_batch` runs
thousands of configurations through pytorch-kinematics on the URDF generated
from the same data (:func:`urdf_text`; the committed copy beside the YAML is
checked byte for byte by the tests), torch imported only there.

IK (:meth:`Chain.ik`) is damped least squares (Levenberg-Marquardt: the
damping falls after a step that reduces the error and rises after one that
does not), each step clipped to the joint limits, restarted from the seed,
home and seeded random configurations until one converges. It is a local
solver: it finds *a* solution near its seed, which is what a straight-line
move needs (the next sample starts from the last).

Run ``python -m softlab_plugins.arms.chain`` to regenerate the URDFs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from softlab.lazyimport import module
from softlab.errors import DeviceFault, Location, SoftlabError

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

DATA_DIR = Path(__file__).resolve().parents[2] / "devices" / "arms"
#: arm name -> data file in ``devices/arms``
ARMS = {"sawyer": "sawyer.yaml", "lbr_iiwa14": "lbr_iiwa14.yaml"}

#: IK converges when the wrist is this close (m, rad) to the target
POS_TOL = 1e-5
ROT_TOL = 1e-4
#: a start that has not cut its squared error to STALL_RATIO of what it was STALL_ITERS iterations before
#: has stalled (against a limit, or far from any solution) and gives the next start its turn
STALL_ITERS = 10
STALL_RATIO = 0.95  # 0.8 gave up on 3 of the 195 cold Sawyer targets that 0.95 solves
#: a pose further than this from the arm's base is refused before any IK (no lab arm reaches 5 m)
MAX_REACH_M = 5.0


# -- rotations (quaternions w x y z) -------------------------------------------------------------------


def quat_to_mat(q: Any) -> np.ndarray:
    w, x, y, z = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def mat_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w x y z, w >= 0) of a rotation matrix (Shepperd's method: stable for every angle)."""
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > 0:
        s = 2.0 * math.sqrt(1.0 + t)
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = np.array([(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s])
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = np.array([(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s])
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = np.array([(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s])
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def rotvec(R: np.ndarray) -> np.ndarray:
    """The rotation vector (axis × angle, rad) of a rotation matrix, through its quaternion (no arccos near 0 or π)."""
    q = mat_to_quat(R)
    s = np.linalg.norm(q[1:])
    if s < 1e-12:
        return np.zeros(3)
    return q[1:] * (2.0 * math.atan2(s, q[0]) / s)


def transform(pos: Any = (0, 0, 0), quat: Any = (1, 0, 0, 0)) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = quat_to_mat(quat)
    T[:3, 3] = pos
    return T


def check_pose(pos: Any, quat: Any, device: str) -> tuple[np.ndarray, np.ndarray]:
    """A commanded wrist pose as (pos(3), unit quat(4)); DeviceFault(kind="command") unless both are finite
    and the quaternion's norm is within 10 % of 1 (a zero or garbage quaternion is a bug upstream, not a pose)."""
    try:
        p = np.asarray(pos, dtype=float)
        q = np.asarray(quat, dtype=float)
    except (TypeError, ValueError):
        raise DeviceFault(f"{device}: a pose is pos (3 numbers, m) and quat (4 numbers, w x y z); got {pos!r}, {quat!r}",
                          device=device, kind="command") from None
    if p.shape != (3,) or q.shape != (4,):
        raise DeviceFault(f"{device}: a pose is pos (3 numbers, m) and quat (4 numbers, w x y z); "
                          f"got shapes {p.shape} and {q.shape}", device=device, kind="command")
    if not (np.isfinite(p).all() and np.isfinite(q).all()):
        raise DeviceFault(f"{device}: refused a pose that is not finite (pos {p.tolist()}, quat {q.tolist()}): "
                          "NaN/inf is an input, not a pose", device=device, kind="command")
    n = float(np.linalg.norm(q))
    if not 0.9 <= n <= 1.1:
        raise DeviceFault(f"{device}: quat {q.tolist()} is not a unit quaternion (norm {n:.3g})",
                          device=device, kind="command")
    return p, q / n


# -- the data file -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Joint:
    name: str
    link: str
    offset: np.ndarray  # 4x4 parent-from-body (before the joint's rotation)
    lower: float
    upper: float


@dataclass(frozen=True)
class ArmSpec:
    """One arm's chain as written in its data file."""

    name: str
    source: str
    base_link: str
    joints: tuple[Joint, ...]
    flange_link: str
    flange: np.ndarray  # 4x4 last-link-from-flange
    home: np.ndarray
    file: str

    @property
    def lower(self) -> np.ndarray:
        return np.array([j.lower for j in self.joints])

    @property
    def upper(self) -> np.ndarray:
        return np.array([j.upper for j in self.joints])

    @property
    def names(self) -> list[str]:
        return [j.name for j in self.joints]


def _spec_error(src: Any, path: tuple, message: str, file: str) -> SoftlabError:
    where = src.locate(path) if src is not None else Location(file, None, None, path)
    return SoftlabError(message, where, hint="fix the arm's data file (see the comments at its top)")


def parse_spec(text: str, file: str) -> ArmSpec:
    """An ArmSpec from a data file's text; SoftlabError (file, line, key) for anything not a sound chain."""
    from softlab.protocol.yamlsrc import parse

    src, problems = parse(text, file)
    if problems:
        p = problems[0]
        raise SoftlabError(p.message, p.where, p.hint)
    d = src.data

    def need(path: tuple, kind: type | tuple, what: str):
        node: Any = d
        for k in path:
            ok = isinstance(node, dict) and k in node if isinstance(k, str) else isinstance(node, list) and k < len(node)
            if not ok:
                raise _spec_error(src, path, f"missing {what}", file)
            node = node[k]
        if not isinstance(node, kind) or isinstance(node, bool):
            raise _spec_error(src, path, f"{what} must be {getattr(kind, '__name__', 'a value')}", file)
        return node

    def numbers(path: tuple, n: int, what: str) -> np.ndarray:
        v = need(path, list, what)
        if len(v) != n or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v):
            raise _spec_error(src, path, f"{what} must be {n} numbers, got {v!r}", file)
        a = np.array(v, float)
        if not np.isfinite(a).all():
            raise _spec_error(src, path, f"{what} must be finite, got {v!r}", file)
        return a

    def number(path: tuple, what: str) -> float:
        v = need(path, (int, float), what)
        if not math.isfinite(float(v)):
            raise _spec_error(src, path, f"{what} must be finite, got {v!r}", file)
        return float(v)

    def quat(path: tuple) -> np.ndarray:
        q = numbers(path, 4, "quat (w x y z)")
        if np.linalg.norm(q) < 1e-9:
            raise _spec_error(src, path, "quat must not be zero", file)
        return q

    if not isinstance(d, dict) or d.get("format") != 1:
        raise _spec_error(src, ("format",), "an arm data file starts with 'format: 1'", file)
    joints = []
    for i, _ in enumerate(need(("joints",), list, "joints (a list)")):
        at = ("joints", i)
        axis = numbers(at + ("axis",), 3, "axis")
        if not np.allclose(axis, [0, 0, 1]):
            raise _spec_error(src, at + ("axis",), "every joint rotates about its body's local z: axis [0, 0, 1]", file)
        lo, hi = number(at + ("lower",), "lower limit (rad)"), number(at + ("upper",), "upper limit (rad)")
        if not -2 * math.pi <= lo < hi <= 2 * math.pi:
            raise _spec_error(src, at, f"limits must satisfy -2π <= lower < upper <= 2π, got {lo}, {hi}", file)
        joints.append(Joint(need(at + ("name",), str, "joint name"), need(at + ("link",), str, "link name"),
                            transform(numbers(at + ("pos",), 3, "pos (m)"), quat(at + ("quat",))), lo, hi))
    if not joints:
        raise _spec_error(src, ("joints",), "an arm has at least one joint", file)
    home = numbers(("home",), len(joints), f"home ({len(joints)} joint angles, rad)")
    lo, hi = np.array([j.lower for j in joints]), np.array([j.upper for j in joints])
    if ((home < lo) | (home > hi)).any():
        raise _spec_error(src, ("home",), "home must lie inside the joint limits", file)
    flange = transform(numbers(("flange", "pos"), 3, "flange pos (m)"), quat(("flange", "quat")))
    return ArmSpec(need(("name",), str, "name"), need(("source",), str, "source (where the numbers come from)"),
                   need(("base_link",), str, "base_link"), tuple(joints), need(("flange", "link"), str, "flange link"),
                   flange, home, file)


@lru_cache(maxsize=8)
def load_spec(arm: str) -> ArmSpec:
    """The ArmSpec of a named arm (``sawyer``, ``lbr_iiwa14``) from ``devices/arms``."""
    if arm not in ARMS:
        from softlab.errors import did_you_mean

        raise SoftlabError(f"no arm data for '{arm}'", hint=did_you_mean(arm, ARMS) or f"known: {', '.join(ARMS)}")
    path = DATA_DIR / ARMS[arm]
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SoftlabError(f"cannot read the arm data file {path.name}: {exc.strerror}", Location(str(path)),
                           hint="the arms' data files live in the repository's devices/arms") from None
    return parse_spec(text, f"devices/arms/{ARMS[arm]}")


# -- URDF for pytorch-kinematics -----------------------------------------------------------------------


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF's fixed-axis roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if math.hypot(R[0, 0], R[1, 0]) < 1e-9:  # gimbal lock: put all of it in yaw
        return 0.0, pitch, math.atan2(-R[0, 1], R[1, 1])
    return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])


def _origin(T: np.ndarray) -> str:
    xyz = " ".join(f"{v + 0.0:.17g}" for v in T[:3, 3])
    rpy = " ".join(f"{v + 0.0:.17g}" for v in _rpy(T[:3, :3]))
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def urdf_text(spec: ArmSpec) -> str:
    """A kinematics-only URDF of the chain (no inertias or meshes), generated from the data file."""
    out = [f'<?xml version="1.0"?>', f"<!-- generated from {spec.file} by softlab_plugins.arms.chain; do not edit -->",
           f'<robot name="{spec.name}">', f'  <link name="{spec.base_link}"/>']
    parent = spec.base_link
    for j in spec.joints:
        out += [f'  <link name="{j.link}"/>', f'  <joint name="{j.name}" type="revolute">',
                f'    <parent link="{parent}"/>', f'    <child link="{j.link}"/>', f"    {_origin(j.offset)}",
                '    <axis xyz="0 0 1"/>', f'    <limit lower="{j.lower!r}" upper="{j.upper!r}" effort="0" velocity="0"/>',
                "  </joint>"]
        parent = j.link
    out += [f'  <link name="{spec.flange_link}"/>', f'  <joint name="{spec.flange_link}_fixed" type="fixed">',
            f'    <parent link="{parent}"/>', f'    <child link="{spec.flange_link}"/>', f"    {_origin(spec.flange)}",
            "  </joint>", "</robot>", ""]
    return "\n".join(out)


def urdf_path(arm: str) -> Path:
    return DATA_DIR / (Path(ARMS[arm]).stem + ".urdf")


@lru_cache(maxsize=4)
def _torch_chain(urdf: str, end_link: str):
    import pytorch_kinematics as pk
    import torch

    # built in float32 (a float64 build of a SerialChain fails in pk 0.10), then moved to float64
    return pk.build_serial_chain_from_urdf(urdf, end_link).to(dtype=torch.float64)


# -- the chain placed in the world ---------------------------------------------------------------------


class Chain:
    """One arm's kinematics, in the world frame, from base (world-from-base) to the wrist (tool: flange-from-wrist)."""

    def __init__(self, spec: ArmSpec, base: np.ndarray | None = None, tool: np.ndarray | None = None):
        self.spec = spec
        self._base = np.eye(4) if base is None else np.array(base, float)
        self._base_rows = [tuple(float(x) for x in row) for row in self._base[:3]]
        self._tool = np.eye(4) if tool is None else np.array(tool, float)
        self.n = len(spec.joints)
        self.lower, self.upper, self.home = spec.lower, spec.upper, spec.home.copy()
        self._rows = [tuple(float(x) for x in j.offset[:3].ravel()) for j in spec.joints]
        self._end = spec.flange @ self._tool
        # an upper bound of the reach: no wrist is further from the first joint's origin (on the first axis,
        # fixed in the base) than the sum of the offsets that follow it, the flange and the hand mount
        self._shoulder = (self._base @ spec.joints[0].offset)[:3, 3]
        self.reach = (sum(float(np.linalg.norm(j.offset[:3, 3])) for j in spec.joints[1:])
                      + float(np.linalg.norm(spec.flange[:3, 3])) + float(np.linalg.norm(self._tool[:3, 3])))

    @property
    def base(self) -> np.ndarray:
        """World-from-base (4x4); fixed at construction (the FK holds it as floats)."""
        return self._base.copy()

    @property
    def tool(self) -> np.ndarray:
        """Flange-from-wrist (4x4); fixed at construction."""
        return self._tool.copy()

    def within_limits(self, q: np.ndarray, margin: float = 0.0) -> bool:
        return bool(((q >= self.lower - margin) & (q <= self.upper + margin)).all())

    def _frames(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(joint axes (n, 3), joint origins (n, 3), world-from-wrist 4x4) for one configuration.

        Plain float arithmetic on the rows of R and p: for 3x3 blocks numpy's per-call overhead costs more
        than the arithmetic (bench_arm_kinematics prints the cost per call).
        """
        (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz) = self._base_rows
        axes, origins = [], []
        for (o00, o01, o02, ox, o10, o11, o12, oy, o20, o21, o22, oz), qi in zip(self._rows, q):
            px, py, pz = (px + r00 * ox + r01 * oy + r02 * oz, py + r10 * ox + r11 * oy + r12 * oz,
                          pz + r20 * ox + r21 * oy + r22 * oz)
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = (
                r00 * o00 + r01 * o10 + r02 * o20, r00 * o01 + r01 * o11 + r02 * o21, r00 * o02 + r01 * o12 + r02 * o22,
                r10 * o00 + r11 * o10 + r12 * o20, r10 * o01 + r11 * o11 + r12 * o21, r10 * o02 + r11 * o12 + r12 * o22,
                r20 * o00 + r21 * o10 + r22 * o20, r20 * o01 + r21 * o11 + r22 * o21, r20 * o02 + r21 * o12 + r22 * o22)
            axes.append((r02, r12, r22))
            origins.append((px, py, pz))
            c, s = math.cos(qi), math.sin(qi)
            # right-multiplying by Rz(q): only the x and y columns change
            r00, r01 = c * r00 + s * r01, c * r01 - s * r00
            r10, r11 = c * r10 + s * r11, c * r11 - s * r10
            r20, r21 = c * r20 + s * r21, c * r21 - s * r20
        T = np.array([[r00, r01, r02, px], [r10, r11, r12, py], [r20, r21, r22, pz], [0.0, 0.0, 0.0, 1.0]])
        return np.array(axes), np.array(origins), T @ self._end

    def fk(self, q: Any) -> np.ndarray:
        """World-from-wrist (4x4) of one configuration (rad)."""
        return self._frames(np.asarray(q, float))[2]

    def pose(self, q: Any) -> tuple[np.ndarray, np.ndarray]:
        T = self.fk(q)
        return T[:3, 3].copy(), mat_to_quat(T[:3, :3])

    def jacobian(self, q: Any) -> tuple[np.ndarray, np.ndarray]:
        """(geometric Jacobian 6 x n [v; ω] of the wrist origin in the world frame, world-from-wrist 4x4)."""
        axes, origins, T = self._frames(np.asarray(q, float))
        a, d = axes.T, (T[:3, 3] - origins).T
        J = np.empty((6, self.n))
        J[0] = a[1] * d[2] - a[2] * d[1]  # z_i x (p_wrist - p_i), written out (np.cross is slow on small arrays)
        J[1] = a[2] * d[0] - a[0] * d[2]
        J[2] = a[0] * d[1] - a[1] * d[0]
        J[3:] = a
        return J, T

    def fk_batch(self, q: Any) -> np.ndarray:
        """World-from-wrist (m, 4, 4) of m configurations through pytorch-kinematics (float64)."""
        import torch

        qa = np.asarray(q, dtype=float).reshape(-1, self.n)
        M = _torch_chain(urdf_text(self.spec), self.spec.flange_link).forward_kinematics(torch.as_tensor(qa)).get_matrix().numpy()
        return self._base @ M @ self._tool

    @staticmethod
    def error(T: np.ndarray, target: np.ndarray) -> np.ndarray:
        """[position error; rotation vector] (world frame) from T to target."""
        return np.concatenate([target[:3, 3] - T[:3, 3], rotvec(target[:3, :3] @ T[:3, :3].T)])

    def _solve(self, target: np.ndarray, q: np.ndarray, iters: int) -> tuple[np.ndarray, float, float]:
        lam = 1e-2
        J, T = self.jacobian(q)
        e = self.error(T, target)
        cost = float(e @ e)
        mark = cost
        for k in range(iters):
            if np.linalg.norm(e[:3]) < POS_TOL and np.linalg.norm(e[3:]) < ROT_TOL:
                break
            if k % STALL_ITERS == STALL_ITERS - 1:  # stalled (against a limit, or no solution near): next start
                if cost > STALL_RATIO * mark:
                    break
                mark = cost
            dq = J.T @ np.linalg.solve(J @ J.T + lam * np.eye(6), e)
            qn = np.clip(q + dq, self.lower, self.upper)
            Jn, Tn = self.jacobian(qn)
            en = self.error(Tn, target)
            cn = float(en @ en)
            if cn < cost:
                q, J, T, e, cost = qn, Jn, Tn, en, cn
                lam = max(lam * 0.3, 1e-6)
            else:
                lam *= 5.0
                if lam > 1e3:
                    break
        return q, float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))

    def ik(self, target: np.ndarray, seed: Any = None, *, restarts: int = 8, iters: int = 100,
           rng_seed: int = 0) -> tuple[np.ndarray | None, str | None]:
        """(q, None) with the wrist at ``target`` (world-from-wrist 4x4) inside the limits, or (None, reason).

        Tries the seed (default home), then home, then ``restarts`` random
        configurations drawn from a generator seeded with ``rng_seed`` (the
        same target gives the same answer on every call and machine).
        """
        target = np.asarray(target, float)
        reach = np.linalg.norm(target[:3, 3] - self._base[:3, 3])
        if reach > MAX_REACH_M:
            return None, f"the pose is {reach:.2f} m from the arm's base (over {MAX_REACH_M:g} m)"
        far = float(np.linalg.norm(target[:3, 3] - self._shoulder))
        if far > self.reach:
            return None, (f"the wrist would be {far:.3f} m from the first joint, beyond the arm's "
                          f"{self.reach:.3f} m reach")
        seeds = [self.home] if seed is None else [np.clip(np.asarray(seed, float), self.lower, self.upper), self.home]
        rng = np.random.default_rng(rng_seed)
        best = (math.inf, math.inf)
        for k in range(len(seeds) + restarts):
            q0 = seeds[k] if k < len(seeds) else rng.uniform(self.lower, self.upper)
            q, ep, er = self._solve(target, q0, iters)
            if ep < POS_TOL and er < ROT_TOL:
                return q, None
            best = min(best, (ep, er))
        return None, (f"the IK found no joint configuration inside the limits that puts the wrist there "
                      f"({len(seeds) + restarts} starts; closest {best[0] * 1000:.1f} mm, {math.degrees(best[1]):.1f}° away)")

    def reachable(self, pos: Any, quat: Any, seed: Any = None) -> str | None:
        """None when an IK solution inside the joint limits exists for the wrist pose, else the reason."""
        p, q = check_pose(pos, quat, self.spec.name)
        return self.ik(transform(p, q), seed)[1]


def base_transform(pos: Any, yaw: float) -> np.ndarray:
    """World-from-base of an arm standing upright at ``pos`` (m), turned by ``yaw`` (rad) about z."""
    return transform(pos, (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)))


def main() -> None:  # pragma: no cover - a maintenance command
    for arm in ARMS:
        path = urdf_path(arm)
        path.write_text(urdf_text(load_spec(arm)), encoding="utf-8")
        print(f"wrote {path.name}")


if __name__ == "__main__":  # pragma: no cover
    main()

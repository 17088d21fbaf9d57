"""The RBO Hand 2 in MuJoCo with magnets on its bodies: dipole wrenches applied at every physics step.

The hand is the closure-signature plugin's lumped-parameter model
(:mod:`softlab_plugins.hands.rbo_hand2.model`: 6 rigid segments per finger
on compliant hinges, pressure p puts ``LEVER * p`` on every hinge, input =
p / 80 kPa through the chambers' 0.15 s lag). Two things are added here, on a
copy of its MJCF, for ch. 2:

- *lateral compliance* of the fingers that carry magnets: each segment of
  those fingers gets a second hinge about its own z axis (sideways, the
  adduction/abduction direction the PneuFlex cannot drive but can be pushed
  in) with ``lateral_ratio`` × the bending stiffness of that segment, and a
  rest angle (``splay``) that sets the fingers' initial spread. Without it a
  planar finger could not follow a lateral displacement (guidance's 10 mm)
  nor be adducted at all (§2.3.1).
- *bodies of the scenarios*: a fixed target (a permanent magnet in a small
  sphere standing for the object's surface), a table and a free comb
  (15 × 5 × 0.3 cm, 25 g).

Magnets are point dipoles (Eqs. 2.3-2.5, :mod:`softlab_plugins.magnetics.physics`)
fixed in their body's frame, so their moments rotate with the bodies. Every
step: ``mj_step1`` (kinematics of the current state), then for each pair the
force and torque of Eq. 2.4/2.5 on each dipole (``-F`` and its own torque on
the other, §2.3.1 Eqs. 2.7-2.8), put in ``xfrc_applied`` at the body's centre
of mass (plus the moment ``(p_dipole - p_com) × F``), then ``mj_step2``.
The U-core of §2.2.2 acts on the comb as a force along the gap. The hand
model has no gravity (its segments are light and the thesis's figures show
no sag); the comb's weight is applied as a force, so it alone falls.

Node mapping (the thesis's lumped "nodes" onto this model's bodies, stated
once here and in docs/ch2_magnetics.md): node 8 of a finger is its
fingertip, the end of the distal segment (``<finger>_seg5``, site
``<finger>_tip``); node 4 of the palm is the centre of the palm's palmar face
under the middle finger's base (``palm_body``, (32, 10, -8) mm in the wrist
frame). ``mujoco`` is imported inside the functions only.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Any

from softlab.lazyimport import module

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

SEGMENTS = 6
PALM_NODE4 = (0.032, 0.010, -0.008)  # m, wrist frame: node 4 of the palm
TIP_RADIUS = 0.009  # m, the segments' capsule radius (the model's RADIUS)
TARGET_RADIUS = 0.005  # m, the target's sphere (half the N52 cylinder's 10 mm)
COMB_SIZE = (0.15, 0.05, 0.003)  # m: l2 along x (the fingers), l1 across, l3 thick
COMB_MASS = 0.025  # kg
G = 9.81
# m: closer than this the two magnets' bodies overlap (5 mm: half a 10 mm magnet each); the force is
# taken at this distance, where the point-dipole model has long stopped holding (§2.4), so that a
# contact the soft model lets through does not meet a 1/r^4 singularity
MIN_SEPARATION = 0.005


@dataclass
class Dipole:
    """A point dipole fixed in a body: ``moment`` (A·m²) and ``pos`` (m) in the body's frame."""

    name: str
    body: str
    moment: tuple[float, float, float]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    site: str | None = None  # take the position from this site instead of pos


@dataclass
class SceneSpec:
    """What to build: which fingers are compliant sideways, the bodies, the magnets."""

    lateral_fingers: tuple[str, ...] = ()
    lateral_ratio: float = 4.0
    splay: dict[str, float] = field(default_factory=dict)  # finger -> rest angle (rad) of each lateral hinge
    target: tuple[float, float, float] | None = None  # m, world: a fixed sphere with the object's magnet
    comb_at: float | None = None  # m, world z of the comb's centre (on a table below it)
    dipoles: list[Dipole] = field(default_factory=list)
    ucore: dict | None = None  # {"turns", "current", "area", "face_z"}: U-core at the palm pulling the comb


def _cross3(a, b) -> list[float]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def pair_wrench(m1, m2, r) -> tuple[list[float], list[float], list[float]]:
    """Eqs. 2.3-2.4 for one pair in plain floats: (F on dipole 2, B of 1 at 2, B of 2 at 1).

    The same arithmetic as :func:`softlab_plugins.magnetics.physics.dipole_force_kernel` and
    ``dipole_field_kernel`` (a test holds them together), for 3-vectors: numpy's per-call cost is
    several times the arithmetic here, and this runs before every 1 ms physics step. Separations below
    ``MIN_SEPARATION`` are taken at it (the magnets' bodies touch; the point-dipole model has long
    stopped holding there, §2.4, and a soft contact must not meet a 1/r^4 singularity).
    """
    rr = r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
    if rr < MIN_SEPARATION * MIN_SEPARATION:
        s = MIN_SEPARATION / max(math.sqrt(rr), 1e-12)
        r = [r[0] * s, r[1] * s, r[2] * s]
        rr = MIN_SEPARATION * MIN_SEPARATION
    inv2 = 1.0 / rr
    inv3 = inv2 * math.sqrt(inv2)
    a = m1[0] * r[0] + m1[1] * r[1] + m1[2] * r[2]
    b = m2[0] * r[0] + m2[1] * r[1] + m2[2] * r[2]
    k5 = 3e-7 * inv3 * inv2  # 3 mu0 / (4 pi r^5)
    c = m1[0] * m2[0] + m1[1] * m2[1] + m1[2] * m2[2] - 5.0 * a * b * inv2
    f = [k5 * (c * r[i] + a * m2[i] + b * m1[i]) for i in range(3)]
    b1 = [1e-7 * inv3 * (3.0 * a * inv2 * r[i] - m1[i]) for i in range(3)]  # field of 1 at 2 (at +r)
    b2 = [1e-7 * inv3 * (3.0 * b * inv2 * r[i] - m2[i]) for i in range(3)]  # field of 2 at 1 (at -r: same)
    return f, b1, b2


def _hand_mjcf() -> str:
    from softlab_plugins.hands.rbo_hand2 import model

    return model.mjcf()


def scene_xml(spec: SceneSpec) -> str:
    """The MJCF of the hand with the scene's additions (a modified copy of the RBO Hand 2 model)."""
    from softlab_plugins.hands.rbo_hand2 import model

    root = ET.fromstring(_hand_mjcf())
    bodies = {b.get("name"): b for b in root.iter("body")}
    for finger in spec.lateral_fingers:
        for i in range(SEGMENTS):
            seg = bodies[f"{finger}_seg{i}"]
            k = model.K_FINGER * model.GRADING[i] * spec.lateral_ratio
            ref = spec.splay.get(finger, 0.0)
            j = ET.Element("joint", name=f"{finger}_lat{i}", axis="0 0 1", range="-0.6 0.6",
                           stiffness=f"{k:.6g}", springref=f"{ref:.6g}", damping="0.002")
            seg.insert(1, j)  # after the bending hinge: MuJoCo orders a body's joints as written
    world = root.find("worldbody")
    if spec.target is not None:
        t = ET.SubElement(world, "body", name="target", pos=" ".join(f"{v:.6g}" for v in spec.target))
        ET.SubElement(t, "geom", name="target_sphere", type="sphere", size=f"{TARGET_RADIUS}",
                      contype="64", conaffinity="31")
        ET.SubElement(t, "site", name="target_magnet", pos="0 0 0", size="0.002")
    if spec.comb_at is not None:
        lx, ly, lz = COMB_SIZE
        table_top = spec.comb_at - lz / 2
        tb = ET.SubElement(world, "body", name="table", pos=f"0.04 0.0 {table_top - 0.01:.6g}")
        ET.SubElement(tb, "geom", name="table_top", type="box", size="0.15 0.15 0.01", contype="128",
                      conaffinity="64")
        cb = ET.SubElement(world, "body", name="comb", pos=f"{PALM_NODE4[0]:.6g} {PALM_NODE4[1]:.6g} "
                                                         f"{spec.comb_at:.6g}")
        ET.SubElement(cb, "freejoint", name="comb_free")
        ET.SubElement(cb, "geom", name="comb_plate", type="box", size=f"{lx / 2} {ly / 2} {lz / 2}",
                      mass=f"{COMB_MASS}", contype="64", conaffinity="160")
        ET.SubElement(cb, "site", name="comb_magnet", pos="0 0 0", size="0.002")
    return ET.tostring(root, encoding="unicode")


class MagneticHandSim:
    """One scene in MuJoCo: the hand's chambers commanded in kPa, dipoles' wrenches applied every step."""

    def __init__(self, spec: SceneSpec):
        import mujoco

        from softlab_plugins.hands.rbo_hand2 import model as hand

        self._mj = mujoco
        self.spec = spec
        self.model = mujoco.MjModel.from_xml_string(scene_xml(spec))
        self.data = mujoco.MjData(self.model)
        self.p_finger = hand.P_FINGER
        self.actuators = [mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(self.model.nu)]
        bid = lambda n: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, n)  # noqa: E731
        sid = lambda n: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, n)  # noqa: E731
        self.site = sid
        self.body = bid
        self._dip = [(bid(d.body), sid(d.site) if d.site else -1, np.asarray(d.moment, float),
                      np.asarray(d.pos, float)) for d in spec.dipoles]
        for d, (b, s, _, _) in zip(spec.dipoles, self._dip):
            if b < 0 or (d.site and s < 0):
                raise ValueError(f"dipole {d.name}: no body {d.body!r} or site {d.site!r} in the scene")
        self._bodies = np.array([x[0] for x in self._dip], dtype=int)
        self._sites = np.array([x[1] for x in self._dip], dtype=int)
        self._with_site = self._sites >= 0
        self._local_m = np.array([x[2] for x in self._dip], dtype=float).reshape(-1, 3)
        self._local_pos = np.array([x[3] for x in self._dip], dtype=float).reshape(-1, 3)
        pairs = [(i, j) for i in range(len(self._dip)) for j in range(i + 1, len(self._dip))]
        self._pair_a = np.array([p[0] for p in pairs], dtype=int)
        self._pair_b = np.array([p[1] for p in pairs], dtype=int)
        # a fixed body (no dof, child of the world) passes its wrench into the world: nothing to apply
        self._moving = np.array([not (self.model.body_dofnum[b] == 0 and self.model.body_parentid[b] == 0)
                                 for b in self._bodies], dtype=bool)
        self._comb = bid("comb") if spec.comb_at is not None else -1
        self.scale = np.ones(len(self._dip))  # per-dipole current factor (0 = electromagnet off)
        self.t = 0.0
        self.last_force = np.zeros((len(self._dip), 3))
        self.reset()

    def reset(self) -> None:
        mj = self._mj
        mj.mj_resetData(self.model, self.data)
        # start at the lateral rest angles (the springs' references), not at zero
        for finger, ref in self.spec.splay.items():
            for i in range(SEGMENTS):
                j = mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_JOINT, f"{finger}_lat{i}")
                self.data.qpos[self.model.jnt_qposadr[j]] = ref
        mj.mj_forward(self.model, self.data)
        self.t = 0.0

    def set_pressure(self, kpa: dict[str, float]) -> None:
        """Chamber pressures (kPa) by actuator name; the model's input is p / 80 kPa, clipped to [0, 1]."""
        for name, p in kpa.items():
            i = self.actuators.index(name)
            self.data.ctrl[i] = min(1.0, max(0.0, p * 1e3 / self.p_finger))

    def dipole_state(self) -> tuple[np.ndarray, np.ndarray]:
        """World positions (n, 3) and moments (n, 3) of the dipoles (moments scaled by their current factor)."""
        d = self.data
        R = d.xmat[self._bodies].reshape(-1, 3, 3)
        pos = d.xpos[self._bodies] + np.matmul(R, self._local_pos[..., None])[..., 0]
        if self._with_site.any():
            pos[self._with_site] = d.site_xpos[self._sites[self._with_site]]
        mom = self.scale[:, None] * np.matmul(R, self._local_m[..., None])[..., 0]
        return pos, mom

    def _apply_wrenches(self) -> None:
        d = self.data
        d.xfrc_applied[:] = 0.0
        n = len(self._dip)
        if n:
            pos, mom = self.dipole_state()
            P, M = pos.tolist(), mom.tolist()
            force = [[0.0, 0.0, 0.0] for _ in range(n)]
            torque = [[0.0, 0.0, 0.0] for _ in range(n)]
            for a, b in zip(self._pair_a.tolist(), self._pair_b.tolist()):
                # b relative to a: F acts on b, -F on a (Eq. 2.4, Eqs. 2.7-2.8)
                f, ba, bb = pair_wrench(M[a], M[b], [P[b][k] - P[a][k] for k in range(3)])
                tb, ta = _cross3(M[b], ba), _cross3(M[a], bb)
                for k in range(3):
                    force[b][k] += f[k]
                    force[a][k] -= f[k]
                    torque[b][k] += tb[k]
                    torque[a][k] += ta[k]
            self.last_force = np.array(force)
            for k in np.flatnonzero(self._moving).tolist():
                body = int(self._bodies[k])
                arm = [P[k][j] - float(d.xipos[body][j]) for j in range(3)]
                d.xfrc_applied[body, :3] += force[k]
                d.xfrc_applied[body, 3:] += np.add(torque[k], _cross3(arm, force[k]))
        if self._comb >= 0:
            d.xfrc_applied[self._comb, 2] -= COMB_MASS * G
            u = self.spec.ucore
            if u is not None and u["current"] != 0:
                from softlab_plugins.magnetics.physics import MU0

                gap = max(u["face_z"] - (d.xpos[self._comb][2] + COMB_SIZE[2] / 2), 1e-3)
                f = MU0 * u["turns"] ** 2 * u["current"] ** 2 * u["area"] / (4.0 * gap * gap)
                d.xfrc_applied[self._comb, 2] += f

    def step(self, dt: float) -> None:
        """Advance by dt (s) in model time steps, the wrenches recomputed before each."""
        mj, m, d = self._mj, self.model, self.data
        h = m.opt.timestep
        for _ in range(max(1, int(round(dt / h)))):
            mj.mj_step1(m, d)
            self._apply_wrenches()
            mj.mj_step2(m, d)
            self.t += h

    def site_pos(self, name: str) -> np.ndarray:
        return self.data.site_xpos[self.site(name)].copy()

    def body_pos(self, name: str) -> np.ndarray:
        return self.data.xpos[self.body(name)].copy()

    def body_frame(self, name: str) -> np.ndarray:
        return self.data.xmat[self.body(name)].reshape(3, 3).copy()

    def kinetic_energy(self) -> float:
        """Kinetic energy (J) of the whole model (``mj_energyVel``)."""
        self._mj.mj_energyVel(self.model, self.data)
        return float(self.data.energy[1])

    def elastic_energy(self) -> float:
        """Energy (J) stored in the hinges' springs (``mj_energyPos``, no gravity in the hand model)."""
        self._mj.mj_energyPos(self.model, self.data)
        return float(self.data.energy[0])


def settle(sim: MagneticHandSim, seconds: float = 1.5, dt: float = 0.01) -> None:
    """Run the scene until it is at rest (the chambers' lag is 0.15 s; 1.5 s is ten lags)."""
    for _ in range(int(round(seconds / dt))):
        sim.step(dt)


from pydantic import BaseModel, ConfigDict, Field  # noqa: E402

from softlab.api import World  # noqa: E402


class MagneticHandWorld(World):
    """The RBO Hand 2 in MuJoCo with magnets; the method builds each trial's scene (:class:`SceneSpec`)."""

    name = "magnetic_hand"
    summary = "RBO Hand 2 (MuJoCo) with point-dipole magnets and U-cores applied each step (thesis ch. 2)"

    class Options(BaseModel):
        """Options of the magnetic-hand world (the assumptions ch. 2 needs beyond the ch. 1 model)."""

        model_config = ConfigDict(extra="forbid")
        lateral_ratio: float = Field(4.0, gt=0, le=1000, description="sideways / bending stiffness of a "
                                                                      "finger carrying a magnet")

    def __init__(self, options=None, seed: int = 0):
        super().__init__(options, seed)
        self.sim: MagneticHandSim | None = None

    def build(self, spec: SceneSpec, lateral_ratio: float | None = None) -> MagneticHandSim:
        """Build a trial's scene and step it from now on (``lateral_ratio``: the trial's, else the world's)."""
        spec.lateral_ratio = self.options.lateral_ratio if lateral_ratio is None else lateral_ratio
        self.sim = MagneticHandSim(spec)
        return self.sim

    def reset(self, trial: Any, participant: Any) -> None:
        self.sim = None  # each trial builds its own scene

    def step(self, dt: float) -> None:
        if self.sim is not None:
            self.sim.step(dt)

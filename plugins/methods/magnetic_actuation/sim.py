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
  sphere standing for the object's surface), a mug handle (a ring of
  capsules), a table and a free comb (5 × 15 × 0.3 cm, 25 g).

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

import numpy as np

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
    handle: dict | None = None  # {"centre": (x, y, z), "radius": m, "u": axis, "v": axis}: a ring in the u-v plane
    comb_at: float | None = None  # m, world z of the comb's centre (on a table below it)
    dipoles: list[Dipole] = field(default_factory=list)
    ucore: dict | None = None  # {"turns", "current", "area", "face_z"}: U-core at the palm pulling the comb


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
    if spec.handle is not None:
        h = spec.handle
        c, rad = np.asarray(h["centre"], float), float(h["radius"])
        u, v = np.asarray(h["u"], float), np.asarray(h["v"], float)
        hb = ET.SubElement(world, "body", name="handle", pos=" ".join(f"{x:.6g}" for x in c))
        n = 12
        for k in range(n):  # a ring of capsules across the finger's path (the handle's opening)
            a0, a1 = 2 * math.pi * k / n, 2 * math.pi * (k + 1) / n
            p0 = rad * (math.cos(a0) * u + math.sin(a0) * v)
            p1 = rad * (math.cos(a1) * u + math.sin(a1) * v)
            ET.SubElement(hb, "geom", name=f"handle_{k}", type="capsule", size="0.004",
                          fromto=" ".join(f"{v:.6g}" for v in (*p0, *p1)), contype="64", conaffinity="31")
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
        pos = np.empty((len(self._dip), 3))
        mom = np.empty((len(self._dip), 3))
        for k, (b, s, m, p) in enumerate(self._dip):
            R = d.xmat[b].reshape(3, 3)
            pos[k] = d.site_xpos[s] if s >= 0 else d.xpos[b] + R @ p
            mom[k] = self.scale[k] * (R @ m)
        return pos, mom

    def _apply_wrenches(self) -> None:
        from softlab_plugins.magnetics.physics import dipole_field_kernel, dipole_force_kernel

        d = self.data
        d.xfrc_applied[:] = 0.0
        n = len(self._dip)
        if n:
            pos, mom = self.dipole_state()
            force = np.zeros((n, 3))
            torque = np.zeros((n, 3))
            for a in range(n):
                for b in range(a + 1, n):
                    r = pos[b] - pos[a]  # b relative to a: F acts on b, -F on a (Eq. 2.4, Eqs. 2.7-2.8)
                    dist = float(np.sqrt(r @ r))
                    if dist < MIN_SEPARATION:  # the magnets' bodies touch: no point dipoles closer (§2.4)
                        r = r * (MIN_SEPARATION / max(dist, 1e-9))
                    f = dipole_force_kernel(mom[a], mom[b], r)
                    force[b] += f
                    force[a] -= f
                    torque[b] += np.cross(mom[b], dipole_field_kernel(mom[a], r))
                    torque[a] += np.cross(mom[a], dipole_field_kernel(mom[b], -r))
            self.last_force = force
            for k, (b, _, _, _) in enumerate(self._dip):
                if self.model.body_dofnum[b] == 0 and self.model.body_parentid[b] == 0:
                    continue  # a fixed body: its wrench goes into the world
                d.xfrc_applied[b, :3] += force[k]
                d.xfrc_applied[b, 3:] += torque[k] + np.cross(pos[k] - d.xipos[b], force[k])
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

    def build(self, spec: SceneSpec) -> MagneticHandSim:
        """Build a trial's scene (the world's lateral stiffness applies) and step it from now on."""
        spec.lateral_ratio = self.options.lateral_ratio
        self.sim = MagneticHandSim(spec)
        return self.sim

    def reset(self, trial: Any, participant: Any) -> None:
        self.sim = None  # each trial builds its own scene

    def step(self, dt: float) -> None:
        if self.sim is not None:
            self.sim.step(dt)

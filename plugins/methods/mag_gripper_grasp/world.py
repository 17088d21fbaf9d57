"""The ``mag_gripper_table`` world: the Mag-Gripper over a garment with an embedded ferromagnetic plate (thesis §3.3).

MuJoCo scene, everything in metres, z up, the table's top at z = 0:

- the gripper's mount: a mocap body moved by a velocity command (what the
  ``velocity_arm`` device's sim backend drives: ``sim.command_twist`` and
  ``sim.plate_pose``; translations only, first-order lag ``TAU_ARM``);
- the electromagnet: a body on a slide joint under the mount, pushed out by
  the actuator's stroke (``linkage.magnet_extension``, 0-2 cm). The FSR is a
  0.4 mm thin disc of 3 mm radius (facts: "FSR radius ~3 mm") at the centre
  of its face, with a MuJoCo touch sensor on a site of the same size: only
  a contact on those 28 mm² is felt, a plate pressed on the face's rim
  beside it is not (§3.3.4: "the sensor radius was about 3 mm");
- two jaws on slide joints (x: half the linkage's opening each side, 13 cm
  open, a stiff position servo capped at the PQ12's 18 N; z: the tips sink
  below the face as the jaws close, so that closed the tips are the most
  prominent part, but are never aimed more than ``TIP_SINK`` into the table,
  on which they ride pressing at most ``TIP_PRESS``). Their grooved TPU tips
  are soft contacts: ``solref = (0.01, 1)`` (a 10 ms time constant,
  critically damped) and ``solimp = (0.7, 0.95, 0.004)`` (the tip gives up to
  ~4 mm), friction ``TIP_FRICTION`` = 1.2 (grooves) with torsional friction;
- what lies on the table (``object``): the garment, or one of §3.3.5's small
  objects (``objects.py``: a rigid box the magnet pulls by its iron);
- the garment: a 2-D flexcomp grid (``cloth_n`` × ``cloth_n`` vertices over
  ``cloth_size``) with the garment's whole mass (Table 3.2's weights) and a
  vertex radius of half its thickness; it collides with the table only;
- the plate: a square steel plate (``plate_side_mm``, §3.3.1's 1.0, 1.8, 2.5 cm; 7850 kg/m³) at the cloth's
  centre, tied to the centre vertex by a connect constraint; its collision
  box includes the fabric layer over it (the fabric's thickness);
- the pinch (``_update_pinch``): Coulomb friction between the tips and what
  they close on, bounded by 2 μ F_grip (two faces, μ the tips' 1.2, F_grip
  the jaws' squeeze ``grip_force_n``, the PQ12's 18 N). It sticks as a weld
  that engages when both pads touch the plate with the jaws closed below
  ``PINCH_OPENING``, slips when the force it carries exceeds the limit (the
  plate then slides along the pads against kinetic friction of the same
  bound), sticks again when the sliding stops, and lets go when the jaws
  open. The pads' own contacts with the plate are frictionless, so that the
  friction is counted once. A contact-only pinch was tried and does not
  hold (docs/ch3_mag_gripper.md): the 5 × 5 cloth's vertices are 5 cm apart,
  so the pads cannot squeeze fabric, and on the plate the tips' 4 mm soft
  contact lets the 1-2 mm plate slide under a pad as the jaws close (the
  pads ended fully closed over it, their normals pointing down, squeezing
  nothing) or squirt out from between them.

The electromagnet's pull (thesis §2.2.2, the U-core formula of
``softlab_plugins.magnetics.physics.ucore_force``): ``F = mu0 N² i² A_g /
(4 l_g²)`` with N = 1200, i = 0.41 A (the §2.2.2 example's coil: the thesis
gives no KS0320 winding data), ``A_g`` = the smaller of the pole face
(1 cm²) and the plate's area (a small object's iron area), and ``l_g`` the distance from the magnet's
face centre to the plate's top, never less than the fabric's thickness (the
cloth over the plate keeps them apart). It acts along the line from the
plate to the face centre, on the plate only (the magnet hangs on a stiff
joint), applied as ``xfrc_applied`` each physics step while the gripper's
``magnet_on``. The pull is capped at ``max_force_n`` (2 N): the formula diverges as the
gap closes, a real core saturates, and an uncapped pull of tens of newtons on
a 2-4 g plate would carry it through the face within one 2 ms step.
Assumptions: an unsaturated core and plate below the cap, no fringing, a
lateral offset treated as more gap (the formula is for facing poles).
Nothing is tuned to the thesis's results (docs/ch3_mag_gripper.md).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from softlab.lazyimport import module
from softlab.api import World
from softlab.errors import SoftlabError

from .objects import OBJECTS

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

# the garments of Table 3.2: (mass kg, thickness m)
GARMENTS = {"tshirt": (0.125, 0.0004), "pullover": (0.266, 0.0007), "bib": (0.043, 0.0013),
            "towel": (0.148, 0.0025)}
STEEL = 7850.0            # kg/m³
TIMESTEP = 0.002          # s
TAU_ARM = 0.05            # s, the mount's velocity lag
MOUNT_TO_FACE = 0.060     # m, mount to the magnet's face, actuator retracted
TIP_OPEN_ABOVE, TIP_CLOSED_BELOW = 0.006, 0.036  # m, tip bottoms vs the face: open (above), closed (below)
MOUNT_START_Z = 0.25      # m, the mount's height at reset
FLOOR_Z = 0.0             # the table's top
TIP_SIZE = (0.006, 0.015, 0.010)  # half sizes (m): the grooved TPU tip pads
PINCH_OPENING = 0.03      # m, the jaws' opening under which touching pads hold the plate
PINCH_STICK = 0.005       # m/s, the sliding speed under which a slipping pinch sticks again
FACE_RADIUS, FACE_HALF = 0.010, 0.0075  # m, the magnet's cylinder (a KS0320: 20 mm × 15 mm)
FSR_RADIUS = 0.003        # m, the FSR's active area (facts: "FSR radius ~3 mm"; §3.3.4 "about 3 mm")
FSR_HALF = 0.0002         # m, half the FSR's thickness (a thin-film FSR is 0.3-0.5 mm): it stands off the face
TIP_FRICTION = 1.2        # the grooved TPU tips' friction coefficient (the pinch's μ)
TIP_SINK = 0.001          # m, the most the tips' vertical servo aims below the table's top (a light press on it)
TIP_PRESS = 4.0           # N, the most each tip's vertical spring presses on the table (the hollow TPU tip and the
#                           arm's compliance; at 4 N the tips' friction, 1.2 x 4 N, is below the jaws' 18 N: they slide)


class WorldOptions(BaseModel):
    """Options of the ``mag_gripper_table`` world (levels of the same names set them per trial)."""

    model_config = ConfigDict(extra="forbid")
    object: Literal["garment", "box", "comb", "barrette", "paper_clip"] = Field(
        "garment", description="what lies on the table: the garment, or one of §3.3.5's small objects (objects.py)")
    garment: Literal["tshirt", "pullover", "bib", "towel"] = Field("tshirt", description="Table 3.2's garment")
    plate_side_mm: float = Field(18.0, ge=5, le=50, description="mm, side of the square plate (§3.3.1)")
    plate_thickness_mm: float = Field(1.0, ge=0.2, le=5, description="mm, steel")
    cloth_size: float = Field(0.20, ge=0.08, le=0.6, description="m, side of the garment's square")
    cloth_n: int = Field(5, ge=3, le=15, description="vertices per side of the cloth grid (odd: one at the plate)")
    turns: float = Field(1200, gt=0, le=1e5, description="electromagnet windings N")
    current: float = Field(0.41, ge=0, le=5, description="A, coil current i")
    pole_area_cm2: float = Field(1.0, gt=0, le=20, description="cm², pole face A_g")
    grip_force_n: float = Field(18.0, gt=0, le=18, description="N, the jaws' squeeze on what they hold (the PQ12's "
                                "18 N at most): with the tips' μ it bounds the pinch")
    max_force_n: float = Field(2.0, gt=0, le=100, description="N, cap on the pull (the core's saturation; see the module)")
    placement_noise_mm: float = Field(0.0, ge=0, le=20, description="mm, σ of the plate's x/y placement per trial")


def _object_xml(o: WorldOptions) -> tuple[str, str]:
    """(bodies, equalities) of what lies on the table: the garment with its plate, or one §3.3.5 object."""
    if o.object != "garment":
        ob = OBJECTS[o.object]
        hx, hy, hz = (s / 2 for s in ob.size)
        body = f"""
    <body name="plate" pos="0 0 {hz}">
      <freejoint name="plate_free"/>
      <geom name="plate" type="box" size="{hx} {hy} {hz}" mass="{ob.mass}" contype="4" conaffinity="8"
            friction="0.6" rgba="0.8 0.5 0.3 1"/>
    </body>"""
        return body, ""
    mass, thick = GARMENTS[o.garment]
    r = o.plate_side_mm * 5e-4
    hp = o.plate_thickness_mm * 5e-4
    plate_mass = STEEL * (2 * r) ** 2 * 2 * hp
    n = o.cloth_n
    sp = o.cloth_size / (n - 1)
    rad = max(thick / 2, 0.0008)
    centre = (n * n) // 2
    gz = rad + 0.0005
    body = f"""
    <body name="plate" pos="0 0 {gz + hp + thick}">
      <freejoint name="plate_free"/>
      <geom name="plate" type="box" size="{r} {r} {hp + thick}" mass="{plate_mass}" contype="4" conaffinity="8"
            friction="1.0" rgba="0.7 0.7 0.75 1"/>
    </body>
    <flexcomp name="cloth" type="grid" count="{n} {n} 1" spacing="{sp} {sp} {sp}" pos="0 0 {gz}" radius="{rad}"
              dim="2" mass="{mass}">
      <contact condim="3" contype="2" conaffinity="0" selfcollide="none" friction="0.8"/>
      <edge equality="true" damping="0.002"/>
    </flexcomp>"""
    return body, f'<connect body1="plate" body2="cloth_{centre}" anchor="0 0 0" solref="0.004 1"/>'


def _mjcf(o: WorldOptions, extra_bodies: str = "") -> str:
    """The scene; ``extra_bodies`` (MJCF) is added to the worldbody (tests put probes there)."""
    tx, ty, tz = TIP_SIZE
    bodies, connect = _object_xml(o)
    fz = -FACE_HALF - FSR_HALF  # the FSR's centre, on the face
    tip_contact = 'solref="0.01 1" solimp="0.7 0.95 0.004"'
    return f"""
<mujoco model="mag_gripper_table">
  <option timestep="{TIMESTEP}" integrator="implicitfast" cone="elliptic"/>
  <size memory="20M"/>
  <worldbody>
    <geom name="table" type="box" size="0.4 0.4 0.02" pos="0 0 -0.02" contype="1" conaffinity="14" friction="0.8"/>
    <body name="mount" mocap="true" pos="0 0 {MOUNT_START_Z}">
      <geom type="box" size="0.07 0.02 0.01" contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1"/>
      <body name="magnet" pos="0 0 {-MOUNT_TO_FACE + FACE_HALF}">
        <joint name="magnet_slide" type="slide" axis="0 0 1" range="-0.03 0.01" damping="5"/>
        <geom name="face" type="cylinder" size="{FACE_RADIUS} {FACE_HALF}" mass="0.05" contype="8" conaffinity="0"
              solref="0.005 1" rgba="0.6 0.6 0.7 1"/>
        <geom name="fsr_pad" type="cylinder" size="{FSR_RADIUS} {FSR_HALF}" pos="0 0 {fz}" mass="0.0005"
              contype="8" conaffinity="0" solref="0.005 1" rgba="0.9 0.8 0.2 1"/>
        <site name="fsr" type="cylinder" size="{FSR_RADIUS} {FSR_HALF + 0.001}" pos="0 0 {fz}"/>
      </body>
      <body name="jaw_l" pos="0 0 0">
        <joint name="jaw_l_x" type="slide" axis="1 0 0" range="-0.08 0.01" damping="20"/>
        <joint name="jaw_l_z" type="slide" axis="0 0 1" range="-0.12 0.0" damping="10"/>
        <geom name="tip_l" type="box" size="{tx} {ty} {tz}" mass="0.06" contype="8" conaffinity="0"
              condim="4" friction="{TIP_FRICTION} 0.02 0.001" {tip_contact} rgba="0.2 0.6 0.9 1"/>
      </body>
      <body name="jaw_r" pos="0 0 0">
        <joint name="jaw_r_x" type="slide" axis="1 0 0" range="-0.01 0.08" damping="20"/>
        <joint name="jaw_r_z" type="slide" axis="0 0 1" range="-0.12 0.0" damping="10"/>
        <geom name="tip_r" type="box" size="{tx} {ty} {tz}" mass="0.06" contype="8" conaffinity="0"
              condim="4" friction="{TIP_FRICTION} 0.02 0.001" {tip_contact} rgba="0.2 0.6 0.9 1"/>
      </body>
    </body>{bodies}{extra_bodies}
  </worldbody>
  <contact>
    <!-- the pads on the plate (or object): frictionless, their friction is the pinch's (bounded, _update_pinch) -->
    <exclude body1="jaw_l" body2="plate"/>
    <exclude body1="jaw_r" body2="plate"/>
    <pair geom1="tip_l" geom2="plate" condim="1" {tip_contact}/>
    <pair geom1="tip_r" geom2="plate" condim="1" {tip_contact}/>
  </contact>
  <equality>
    {connect}
    <weld name="pinch" body1="jaw_l" body2="plate" active="false" solref="0.004 1"/>
  </equality>
  <actuator>
    <position name="magnet_act" joint="magnet_slide" kp="4000" kv="40"/>
    <position name="jaw_l_xa" joint="jaw_l_x" kp="6000" forcerange="-18 18"/>
    <position name="jaw_r_xa" joint="jaw_r_x" kp="6000" forcerange="-18 18"/>
    <position name="jaw_l_za" joint="jaw_l_z" kp="1000" forcerange="-{TIP_PRESS} {TIP_PRESS}"/>
    <position name="jaw_r_za" joint="jaw_r_z" kp="1000" forcerange="-{TIP_PRESS} {TIP_PRESS}"/>
  </actuator>
  <sensor>
    <touch name="fsr" site="fsr"/>
  </sensor>
</mujoco>
"""


class MountSim:
    """The gripper's mount as the ``velocity_arm`` sim backend sees an end-effector: a twist in, a pose out."""

    def __init__(self, world: "MagGripperTableWorld"):
        self.w = world
        self.cmd = np.zeros(3)
        self.vel = np.zeros(3)

    def command_twist(self, twist: Any) -> None:
        t = np.asarray(twist, dtype=float).reshape(-1)
        if t.shape != (6,) or not np.all(np.isfinite(t)):
            raise SoftlabError(f"twist must be 6 finite numbers, got {twist!r}")
        self.cmd = t[:3].copy()

    def plate_pose(self) -> np.ndarray:
        """The mount's pose (4x4, m): the end-effector the arm moves (the name is the arm device's)."""
        T = np.eye(4)
        T[:3, 3] = self.w.data.mocap_pos[0]
        return T


class MagGripperTableWorld(World):
    """Mag-Gripper, garment with a ferromagnetic plate, table (MuJoCo); the magnet's pull by the U-core formula."""

    name = "mag_gripper_table"
    summary = "Mag-Gripper over a flexcomp garment with an embedded steel plate on a table (thesis ch. 3)"
    Options = WorldOptions
    bodies = ("plate", "garment_lowest")  # what the sim-only mocap_pose roles may report

    def __init__(self, options: BaseModel | None = None, seed: int = 0):
        super().__init__(options, seed)
        import mujoco

        self._mj = mujoco
        self.gripper = None
        self.sim = MountSim(self)
        self._build(self.options)

    # -- building -------------------------------------------------------------------------------
    def _build(self, o: WorldOptions, extra_bodies: str = "") -> None:
        mj = self._mj
        self.o = o
        self.model = mj.MjModel.from_xml_string(_mjcf(o, extra_bodies))
        self.data = mj.MjData(self.model)
        m = self.model
        self._plate = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, "plate")
        self._magnet = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, "magnet")
        self._face_geom = mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, "face")
        self._fsr = m.sensor_adr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_SENSOR, "fsr")]
        self._vert = (m.flex_vertadr[0], m.flex_vertnum[0]) if m.nflex else (0, 0)
        self._pinch = mj.mj_name2id(m, mj.mjtObj.mjOBJ_EQUALITY, "pinch")
        self._tips = (mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, "tip_l"), mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, "tip_r"))
        self._plate_geom = mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, "plate")
        self._jaw_l = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, "jaw_l")
        self._jaw_act = [mj.mj_name2id(m, mj.mjtObj.mjOBJ_ACTUATOR, a) for a in ("jaw_l_xa", "jaw_r_xa")]
        self.pinched = False
        self.slipped = False  # the pinch let go under a load above 2 μ F_grip and the plate slides along the pads
        self.slips = 0        # how often it slipped since the jaws last opened
        self._opening = 1.0   # the gripper's jaw opening at the last step (m)
        if o.object == "garment":
            mass, self.fabric = GARMENTS[o.garment]
            self.plate_half = o.plate_thickness_mm * 5e-4 + self.fabric  # the collision box's half height
            r = o.plate_side_mm * 5e-4
            self.gap_area = min(o.pole_area_cm2 * 1e-4, (2 * r) ** 2)
        else:
            ob = OBJECTS[o.object]
            self.fabric = 0.0
            self.plate_half = ob.size[2] / 2
            self.gap_area = min(o.pole_area_cm2 * 1e-4, ob.iron_area)
        self.last_force = np.zeros(3)
        self._acc = 0.0
        self.sim.cmd[:] = 0.0
        self.sim.vel[:] = 0.0
        mj.mj_forward(self.model, self.data)
        self.rest_plate_z = float(self.data.xpos[self._plate][2])
        self.rest = self.garment_vertices()  # the cloth laid flat: its material coordinates
        if m.nflex:
            adr, num = m.flex_elemdataadr[0], m.flex_elemnum[0]
            self.faces = m.flex_elem[adr:adr + 3 * num].reshape(num, 3).copy()
        else:
            self.faces = np.zeros((0, 3), dtype=int)

    def attach(self, gripper: Any) -> None:
        """Called by the mag_gripper device's sim backend: the world steps it and feeds its FSR."""
        self.gripper = gripper
        gripper.stepper = self.step

    def reset(self, trial: Any = None, participant: Any = None) -> None:
        """A fresh scene for the trial: its levels named like an option set that option (garment, plate ...)."""
        levels = dict(getattr(trial, "levels", {}) or {})
        over = {k: v for k, v in levels.items() if k in WorldOptions.model_fields}
        try:
            o = WorldOptions(**{**self.options.model_dump(), **over})
        except Exception as exc:
            raise SoftlabError(f"trial levels {over} are not valid world options: {exc}") from None
        self._build(o)
        if o.placement_noise_mm > 0:
            rng = np.random.default_rng(getattr(trial, "seed", self.seed))
            dx, dy = rng.normal(0.0, o.placement_noise_mm * 1e-3, 2)
            self.shift_garment(dx, dy)

    def shift_garment(self, dx: float, dy: float) -> None:
        """Move the garment and its plate by (dx, dy) m on the table (before the trial starts)."""
        m, d = self.model, self.data
        for b in range(m.nbody):
            if m.body_mocapid[b] >= 0 or m.body_dofnum[b] == 0:
                continue
            if b in (self._magnet,) or self._mj.mj_id2name(m, self._mj.mjtObj.mjOBJ_BODY, b).startswith("jaw"):
                continue
            adr = m.jnt_qposadr[m.body_jntadr[b]]
            d.qpos[adr] += dx
            d.qpos[adr + 1] += dy
        self._mj.mj_forward(m, d)

    # -- physics --------------------------------------------------------------------------------
    def face_center(self) -> np.ndarray:
        """The magnet face's centre (m, world)."""
        return self.data.xpos[self._magnet] - np.array([0.0, 0.0, FACE_HALF])

    def magnet_pull(self) -> np.ndarray:
        """The U-core force (N, world) on the plate now, were the magnet on (§2.2.2; see the module)."""
        from softlab_plugins.magnetics.physics import ucore_force

        top = self.data.xpos[self._plate] + np.array([0.0, 0.0, self.plate_half])
        r = self.face_center() - top
        r[2] = max(r[2], 0.0)  # pressed against (or into) the face: a zero axial gap, never a push
        dist = float(np.linalg.norm(r))
        gap = max(dist + self.fabric, 1e-4)  # the fabric over the plate is part of the gap (and the FSR's film)
        f = float(ucore_force(self.o.turns, self.o.current, self.gap_area, gap)) if self.o.current > 0 else 0.0
        f = min(f, self.o.max_force_n)
        return f * r / dist if dist > 1e-9 else np.array([0.0, 0.0, f])

    def _physics_step(self) -> None:
        mj, m, d, g = self._mj, self.model, self.data, self.gripper
        # the mount: first-order velocity lag, integrated
        s = self.sim
        s.vel += (s.cmd - s.vel) * (TIMESTEP / (TAU_ARM + TIMESTEP))
        d.mocap_pos[0] = d.mocap_pos[0] + s.vel * TIMESTEP
        if g is not None:
            from softlab_plugins.grippers.mag_gripper import linkage as lk

            pos = g.pot()
            ext = lk.magnet_extension(pos)
            half = lk.opening_from_counts(pos) / 2
            closed = 1.0 - half / (lk.OPEN_WIDTH / 2)
            face_z = -ext  # relative to the retracted face
            tip_z = face_z + TIP_OPEN_ABOVE - (TIP_OPEN_ABOVE + TIP_CLOSED_BELOW) * closed
            d.ctrl[0] = -ext
            d.ctrl[1], d.ctrl[2] = -(half + TIP_SIZE[0]), half + TIP_SIZE[0]
            # tip geoms' centres: their bottoms at tip_z below the retracted face
            z_tip = -MOUNT_TO_FACE + tip_z + TIP_SIZE[2]
            # ... but never aimed more than TIP_SINK into the table: the tips ride on it, pressing lightly, and
            # do not push down on what they hold once the mount lifts
            z_floor = FLOOR_Z - TIP_SINK + TIP_SIZE[2] - d.mocap_pos[0][2]
            d.ctrl[3] = d.ctrl[4] = max(z_tip, z_floor)
            if g.magnet_on:
                self.last_force = self.magnet_pull()
            else:
                self.last_force = np.zeros(3)
        slide = self._kinetic_friction()
        d.xfrc_applied[self._plate, :3] = self.last_force + slide
        d.xfrc_applied[self._jaw_l, :3] = -slide
        mj.mj_step(m, d)
        if g is not None:
            self._opening = g.opening()
            self._update_pinch(self._opening)
            g.set_contact_force(min(1000.0, max(0.0, float(d.sensordata[self._fsr]))))
            g.step(TIMESTEP)

    def grip_force(self) -> float:
        """F_grip (N): the squeeze on each face of what the jaws hold: closed under PINCH_OPENING, both pads on it.

        The jaws' drive stalls on what it holds and pushes with its force, ``grip_force_n`` (the PQ12's
        18 N by default). It is an input, not the pads' contact normals: those do not measure a pinch here
        (the tips ride onto a 1-2 mm plate as they close, and its edges are not squeezed; docs/ch3_mag_gripper.md).
        """
        if self.pinched:
            return self.o.grip_force_n
        if self._opening > PINCH_OPENING:
            return 0.0
        touching = self._touching()
        return self.o.grip_force_n if all(t in touching for t in self._tips) else 0.0

    def _kinetic_friction(self) -> np.ndarray:
        """While the pinch slips: the pads' sliding friction on the plate (N, world), 2 μ F_grip against the
        sliding, never more than stops the plate's own mass within the step against its weight (no chatter)."""
        if not self.slipped:
            return np.zeros(3)
        f = self.friction_limit()
        if f <= 0.0:
            return np.zeros(3)
        v = self._relative_velocity() * (0.0, 1.0, 1.0)  # in the pads' faces (y, z): x is their normal
        speed = float(np.linalg.norm(v))
        if speed < 1e-9:
            return np.zeros(3)
        f = min(f, float(self.model.body_mass[self._plate]) * (speed / TIMESTEP + 9.81))
        return -f * v / speed

    def _touching(self) -> set:
        d, out = self.data, set()
        for k in range(d.ncon):
            c = d.contact[k]
            if self._plate_geom in (c.geom1, c.geom2):
                out.add(c.geom2 if c.geom1 == self._plate_geom else c.geom1)
        return out

    def pinch_force(self) -> float:
        """The force (N) the engaged pinch transmits to the plate (or object) now: the weld's translational part."""
        if not self.pinched:
            return 0.0
        d = self.data
        ne = int(d.ne)  # the equality rows come first in MuJoCo's constraint order: look at those only
        rows = np.flatnonzero(d.efc_id[:ne] == self._pinch)
        return float(np.linalg.norm(d.efc_force[rows[:3]])) if len(rows) >= 3 else 0.0  # its x, y, z rows

    def friction_limit(self) -> float:
        """2 μ F_grip (N): the most the two pads' friction holds (μ the tips', ``TIP_FRICTION``)."""
        return 2.0 * TIP_FRICTION * self.grip_force()

    def _update_pinch(self, opening: float) -> None:
        """The pinch: a constraint that engages when both pads touch the plate under PINCH_OPENING and slips
        (lets go) as soon as the force it transmits exceeds the pads' friction limit 2 μ F_grip.

        A weld while it holds (MuJoCo's implicit constraint: stable at a 2 ms step, where soft contacts let
        a 1-2 mm plate creep out), bounded by Coulomb's law rather than a weld's unlimited force. After a
        slip the plate slides along the pads against their kinetic friction (``_kinetic_friction``); it sticks again
        (static friction) once both pads touch it and it slides slower than PINCH_STICK relative to them.
        """
        m, d = self.model, self.data
        if opening > PINCH_OPENING:
            if self.pinched:
                self._set_pinch(False)
            self.slipped, self.slips = False, 0
            return
        if self.pinched:
            if self.pinch_force() > self.friction_limit():
                self._set_pinch(False)
                self.slipped = True
                self.slips += 1
            return
        touching = self._touching()
        if self.slipped and float(np.linalg.norm(self._relative_velocity())) > PINCH_STICK:
            return  # kinetic: sliding along the pads
        if all(t in touching for t in self._tips):
            mj = self._mj
            b1, b2 = self._jaw_l, self._plate
            R1 = d.xmat[b1].reshape(3, 3)
            rel = R1.T @ (d.xpos[b2] - d.xpos[b1])
            q1inv = np.zeros(4)
            mj.mju_negQuat(q1inv, d.xquat[b1])
            q = np.zeros(4)
            mj.mju_mulQuat(q, q1inv, d.xquat[b2])
            m.eq_data[self._pinch, 0:3] = 0.0
            m.eq_data[self._pinch, 3:6] = rel
            m.eq_data[self._pinch, 6:10] = q
            m.eq_data[self._pinch, 10] = 1.0
            self._set_pinch(True)
            self.slipped = False

    def _relative_velocity(self) -> np.ndarray:
        """Velocity (m/s, world) of the plate (or object) relative to the left jaw."""
        mj, m, d = self._mj, self.model, self.data
        v1, v2 = np.zeros(6), np.zeros(6)
        mj.mj_objectVelocity(m, d, mj.mjtObj.mjOBJ_BODY, self._jaw_l, v1, 0)
        mj.mj_objectVelocity(m, d, mj.mjtObj.mjOBJ_BODY, self._plate, v2, 0)
        return v2[3:] - v1[3:] - self.sim.vel  # the mount is a mocap body: MuJoCo gives it no velocity

    def _set_pinch(self, on: bool) -> None:
        self.data.eq_active[self._pinch] = 1 if on else 0
        self.pinched = on

    def step(self, dt: float) -> None:
        self._acc += float(dt)
        while self._acc >= TIMESTEP - 1e-12:
            self._physics_step()
            self._acc -= TIMESTEP

    # -- what sensors read ------------------------------------------------------------------------
    def garment_vertices(self) -> np.ndarray:
        """The cloth's vertices now (N x 3, m); none (0 x 3) with a small object on the table."""
        a, n = self._vert
        return self.data.flexvert_xpos[a:a + n].copy()

    def lowest_point(self) -> np.ndarray:
        """The lowest point (m) of what lies on the table: the cloth's lowest vertex, or the object's lowest corner."""
        v = self.garment_vertices()
        if len(v) == 0:
            d, g = self.data, self._plate_geom
            half = self.model.geom_size[g]
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
            v = d.geom_xpos[g] + corners @ d.geom_xmat[g].reshape(3, 3).T
        return v[int(np.argmin(v[:, 2]))]

    def cloth_state(self) -> dict:
        """What the sim-only ``cloth_view`` device reports: the cloth's mesh now and laid flat, and the tips.

        ``vertices`` and ``rest`` (N x 3, m), ``faces`` (F x 3), ``half_thickness`` (m, the fabric's),
        ``tip_edges`` (2 x 3: the middle of each tip's inner bottom edge, left then right), ``tip_depth`` (m,
        the tips' extent along y). No cloth (a small object): no vertices, no faces.
        """
        d, (tx, ty, tz) = self.data, TIP_SIZE
        edges = [d.geom_xpos[t] + (sx * tx, 0.0, -tz) for t, sx in zip(self._tips, (1.0, -1.0))]
        return {"vertices": self.garment_vertices(), "rest": self.rest.copy(), "faces": self.faces.copy(),
                "half_thickness": self.fabric / 2, "tip_edges": np.array(edges), "tip_depth": 2 * ty}

    def plate_position(self) -> np.ndarray:
        return self.data.xpos[self._plate].copy()

    def body_pose(self, name: str) -> np.ndarray:
        """Pose (4x4, m) of ``plate`` or of ``garment_lowest`` (``lowest_point``; identity rotation).

        ``plate`` is the centre of the fabric's surface over the plate: the
        point the gripper's face aims at (the thesis's target).
        """
        T = np.eye(4)
        if name == "plate":
            R = self.data.xmat[self._plate].reshape(3, 3)
            T[:3, :3] = R
            T[:3, 3] = self.data.xpos[self._plate] + R[:, 2] * self.plate_half
        elif name == "garment_lowest":
            T[:3, 3] = self.lowest_point()
        else:
            raise KeyError(f"the mag_gripper_table world tracks {self.bodies}, not {name!r}")
        return T

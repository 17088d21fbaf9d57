"""The tabletop scene in MuJoCo (thesis §1.3.1): table, one Table 1.1 object, a wrist carrying a hand model.

Frames: world origin at the centre of the table top, z up; quaternions w x y z. Everything in metres.

- The table is a box whose top is z = 0 (``table_size``), on a floor ``TABLE_HEIGHT`` below: an
  object knocked off falls to the floor. Three frictions, each a parameter: the table geom has
  contact priority 1 and ``finger_table_friction``, so every hand–table contact uses it (the
  lateral pinch of §1.3.4.1 slides the fingers on the table); the objects have priority 2 and
  ``hand_object_friction`` (the hands' silicone and rubber skin, with torsional friction), which
  their contacts with the hand use; object–table and object–floor contacts are explicit pairs
  with ``object_friction``.
- The wrist: a mocap body ``wrist_target`` (what the arm commands: ``set_wrist_target``) and a
  dynamic body ``wrist`` that follows it through a stiff weld (time constant ``WELD_TC``): the
  arm's position control with a little compliance. A mocap body itself cannot push: MuJoCo gives no
  force to a contact between two bodies without degrees of freedom, so a hand welded rigidly to a
  mocap body would press on the table with no force. The ``wrist`` carries the F/T sensor's
  collision cylinder (ATI Gamma: d 75.4 mm, h 33.3 mm, 255 g behind the hand, along −x) and the
  hand model (the committed MJCF of ``devices/hands``) attached with ``MjSpec`` at the hand's wrist
  frame (x towards the middle finger, z out of the back of the hand, §1.1).
- The object: one free body built from :mod:`.objects`' primitives, placed by ``reset`` at a seeded
  random position in the square ``object_region`` and a random yaw, lying ones on their side, then
  left to settle with the hand parked above the table out of the camera's view.
- Wrist F/T (``wrist_wrench``): the sum of ``mj_contactForce`` over the contacts between the hand's
  geoms and anything else (gathered from ``efc_force`` for all contacts at once: with elliptic
  cones that is what mj_contactForce returns, and a test checks it contact by contact), force and
  torque about the wrist origin, in the wrist frame: the load the environment puts on the hand,
  which is what a wrist F/T reads once the hand's weight is tared (its inertial forces are left out:
  the arm moves slowly). MuJoCo's own force/torque sensors at the same place (``ft_force`` /
  ``ft_torque``, parent on hand, weight included) cross-check it in the tests.
- The depth camera: :class:`.depth.DepthCamera` looking down from ``camera_height`` (ray casting).

``mujoco`` is imported when a scene is built, never at module import.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from softlab.errors import SoftlabError, did_you_mean

from .depth import DepthCamera, look_down_pose
from .objects import OBJECTS, ObjectSpec, quat_mul

TABLE_HEIGHT = 0.75  # m, table top above the floor
TABLE_THICKNESS = 0.04
WELD_TC = 0.005  # s, the wrist weld's time constant (critically damped)
FT_RADIUS, FT_HALF, FT_MASS = 0.0377, 0.01665, 0.255  # ATI Gamma
ENV_BIT, WRIST_BIT = 1 << 10, 1 << 11  # collision bits above the hands' own (they use the low 8)
ALL_BITS = 0xFFFF
TORSION = 0.005  # m, torsional friction (a contact patch's radius)
SOFT_SOLREF, SOFT_SOLIMP = (0.02, 1.0), (0.5, 0.95, 0.008, 0.5, 2.0)  # the teddy bear's give
HAND_PREFIX = "hand/"  # the hand model's names in the scene (its sites, actuators: the prefix is stripped in the API)


def _geom_type(mj, kind: str):
    return {"box": mj.mjtGeom.mjGEOM_BOX, "sphere": mj.mjtGeom.mjGEOM_SPHERE, "capsule": mj.mjtGeom.mjGEOM_CAPSULE,
            "cylinder": mj.mjtGeom.mjGEOM_CYLINDER, "ellipsoid": mj.mjtGeom.mjGEOM_ELLIPSOID}[kind]


def _size3(size) -> list[float]:
    s = list(size) + [0.0] * (3 - len(size))
    return [float(v) for v in s[:3]]


def build_spec(o: Any, obj: ObjectSpec):
    """The scene's MjSpec for options ``o`` (see world.TabletopOptions) and one object."""
    import mujoco as mj

    from softlab_plugins.methods.closure_signature.simulate import model_text

    spec = mj.MjSpec()
    spec.modelname = f"tabletop_{o.hand}_{obj.name}"
    spec.option.timestep = o.timestep
    spec.option.integrator = mj.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mj.mjtCone.mjCONE_ELLIPTIC
    # MuJoCo's soft friction lets a squeezed object creep out of a grasp under a steady load (a solver
    # artefact, not slip): harder friction cones (impratio) and the noslip pass remove it (see the docs)
    spec.option.impratio = o.impratio
    spec.option.noslip_iterations = o.noslip_iterations
    spec.compiler.degree = False
    wb = spec.worldbody
    hx, hy = o.table_size[0] / 2, o.table_size[1] / 2
    wb.add_geom(name="table", type=mj.mjtGeom.mjGEOM_BOX, size=[hx, hy, TABLE_THICKNESS / 2],
                pos=[0, 0, -TABLE_THICKNESS / 2], contype=ENV_BIT, conaffinity=ALL_BITS, priority=1,
                friction=[o.finger_table_friction, 0.005, 0.0001], rgba=[0.75, 0.7, 0.6, 1])
    wb.add_geom(name="floor", type=mj.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1], pos=[0, 0, -TABLE_HEIGHT],
                contype=ENV_BIT, conaffinity=ALL_BITS, rgba=[0.4, 0.4, 0.4, 1])
    park = [float(v) for v in o.park_position]
    wb.add_body(name="wrist_target", mocap=True, pos=park)
    wrist = wb.add_body(name="wrist", pos=park)
    wrist.add_freejoint(name="wrist_free")
    wrist.add_geom(name="wrist_ft", type=mj.mjtGeom.mjGEOM_CYLINDER, size=[FT_RADIUS, FT_HALF, 0],
                   pos=[-FT_HALF, 0, 0], quat=[np.sqrt(0.5), 0, np.sqrt(0.5), 0], mass=FT_MASS,
                   contype=WRIST_BIT, conaffinity=0, rgba=[0.5, 0.5, 0.55, 1])
    hand = mj.MjSpec.from_string(model_text(o.hand, o.side))
    hand.option.gravity = spec.option.gravity  # the hand files are for free space (no gravity)
    hand.option.timestep = o.timestep
    hand.option.integrator = spec.option.integrator
    hand.option.cone = spec.option.cone
    palm = hand.body("palm_body")
    palm.add_site(name="ft", pos=[0, 0, 0], size=[0.002, 0, 0])
    frame = wrist.add_frame()
    frame.attach_body(palm, HAND_PREFIX, "")
    body = wb.add_body(name="object", pos=[0, 0, obj.extent[2] / 2 + 0.001])
    body.add_freejoint(name="object_free")
    for i, (p, mass) in enumerate(zip(obj.prims, obj.densities())):
        # the object's own friction and condim are what its contacts with the hand use (priority 2 over the
        # hand's 0); torsional friction (condim 4) lets two fingertips hold it against turning
        g = body.add_geom(name=f"object_{i}", type=_geom_type(mj, p.kind), size=_size3(p.size), pos=list(p.pos),
                          quat=list(p.quat()), mass=mass, contype=ENV_BIT, conaffinity=ALL_BITS, priority=2,
                          condim=4, friction=[o.hand_object_friction, TORSION, 0.0001], rgba=[0.2, 0.5, 0.8, 1])
        if obj.soft:
            g.solref = list(SOFT_SOLREF)
            g.solimp = list(SOFT_SOLIMP)
        # object-table and object-floor: explicit pairs with the object's friction on the table (the dynamic
        # contacts between the world body and the object are excluded below, so there is one of each)
        for ground in ("table", "floor"):
            pair = spec.add_pair(geomname1=ground, geomname2=f"object_{i}", condim=3,
                                 friction=[o.object_friction, o.object_friction, TORSION, 0.0001, 0.0001])
            if obj.soft:
                pair.solref = list(SOFT_SOLREF)
                pair.solimp = list(SOFT_SOLIMP)
    spec.add_exclude(bodyname1="world", bodyname2="object")
    weld = spec.add_equality(type=mj.mjtEq.mjEQ_WELD, name="wrist_weld", name1="wrist_target", name2="wrist",
                             objtype=mj.mjtObj.mjOBJ_BODY, solref=[WELD_TC, 1.0])
    # anchor 0, the wrist exactly at the target (relative pose identity), torque scale 1: MjSpec's default
    # data is not "the pose at compile time" as the XML's is
    data = list(weld.data)
    data[0:11] = [0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1]
    weld.data = data
    for name, kind in (("ft_force", mj.mjtSensor.mjSENS_FORCE), ("ft_torque", mj.mjtSensor.mjSENS_TORQUE)):
        spec.add_sensor(name=name, type=kind, objtype=mj.mjtObj.mjOBJ_SITE, objname=HAND_PREFIX + "ft")
    return spec


def _support(kind: int, size, R, pos, e) -> float:
    """How far geom reaches along unit e (MuJoCo geom types)."""
    import mujoco as mj

    local = R.T @ e
    c = float(pos @ e)
    if kind == mj.mjtGeom.mjGEOM_BOX:
        return c + float(np.abs(local) @ size)
    if kind == mj.mjtGeom.mjGEOM_SPHERE:
        return c + float(size[0])
    if kind == mj.mjtGeom.mjGEOM_CAPSULE:
        return c + abs(float(local[2])) * size[1] + size[0]
    if kind == mj.mjtGeom.mjGEOM_CYLINDER:
        return c + abs(float(local[2])) * size[1] + size[0] * float(np.sqrt(max(0.0, 1.0 - local[2] ** 2)))
    if kind == mj.mjtGeom.mjGEOM_ELLIPSOID:
        return c + float(np.linalg.norm(local * size))
    raise ValueError(f"no support function for geom type {kind}")


class TabletopSim:
    """The simulation the tabletop world's devices share (see the module docstring)."""

    def __init__(self, options: Any, delays: np.ndarray | None = None):
        import mujoco

        self._mj = mujoco
        g = mujoco.mjtGeom
        self._types = tuple(int(t) for t in (g.mjGEOM_BOX, g.mjGEOM_SPHERE, g.mjGEOM_CAPSULE, g.mjGEOM_CYLINDER,
                                             g.mjGEOM_ELLIPSOID))
        self.o = options
        self.hand = options.hand
        self.side = options.side
        self.delays = delays
        self._models: dict[str, Any] = {}
        self.model = self.data = None
        self.object_name = ""
        self.time = 0.0
        self.trial_seed = 0
        self.camera_rng = np.random.default_rng(0)
        self.load(options.object)

    # -- building --------------------------------------------------------------------------------------
    def configure(self, options: Any, delays: np.ndarray | None = None) -> None:
        """New options (another hand, friction, camera ...): the models are rebuilt, the object kept."""
        obj = self.object_name or options.object
        self.o, self.hand, self.side = options, options.hand, options.side
        self.delays = None if delays is None else np.asarray(delays, float)
        self._models.clear()
        self.model = None
        self.object_name = ""
        self.load(obj)

    def load(self, object_name: str) -> None:
        """Make ``object_name`` the scene's object (a compiled model per object, kept)."""
        mj = self._mj
        if object_name not in OBJECTS:
            raise SoftlabError(f"unknown tabletop object '{object_name}'",
                               hint=did_you_mean(object_name, OBJECTS) or f"one of: {', '.join(OBJECTS)}")
        if object_name == self.object_name and self.model is not None:
            return
        if object_name not in self._models:
            self._models[object_name] = build_spec(self.o, OBJECTS[object_name]).compile()
        m = self.model = self._models[object_name]
        self.data = mj.MjData(m)
        self.object_name = object_name
        self.spec = OBJECTS[object_name]
        body = lambda n: mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, n)  # noqa: E731
        self._wrist, self._target, self._object = body("wrist"), body("wrist_target"), body("object")
        self._palm = body(HAND_PREFIX + "palm_body")
        self._mocap = int(m.body_mocapid[self._target])
        self._weld = mj.mj_name2id(m, mj.mjtObj.mjOBJ_EQUALITY, "wrist_weld")
        self._table = mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, "table")
        self._floor = mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, "floor")
        self._obj_q = int(m.jnt_qposadr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, "object_free")])
        self._obj_v = int(m.jnt_dofadr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, "object_free")])
        self._wr_q = int(m.jnt_qposadr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, "wrist_free")])
        self._wr_v = int(m.jnt_dofadr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, "wrist_free")])
        in_hand = np.zeros(m.nbody, bool)
        for b in range(m.nbody):  # the palm's subtree: bodies are ordered parents first
            in_hand[b] = b == self._palm or (b > self._palm and in_hand[m.body_parentid[b]])
        self.hand_bodies = np.flatnonzero(in_hand)
        gb = m.geom_bodyid
        names = [mj.mj_id2name(m, mj.mjtObj.mjOBJ_GEOM, g) or "" for g in range(m.ngeom)]
        self.kind = np.zeros(m.ngeom, dtype=np.int8)  # 0 other, 1 finger, 2 palm, 3 wrist, 4 object
        for g in range(m.ngeom):
            if gb[g] == self._object:
                self.kind[g] = 4
            elif gb[g] == self._wrist or names[g] == HAND_PREFIX + "wrist_plate":
                self.kind[g] = 3
            elif gb[g] == self._palm:
                self.kind[g] = 2
            elif in_hand[gb[g]]:
                self.kind[g] = 1
        self._object_geoms = np.flatnonzero(self.kind == 4)
        self._hand_geoms = np.flatnonzero((self.kind >= 1) & (self.kind <= 3))
        # geoms by type, per part: the lowest-point queries run every control tick
        parts = {"object": self._object_geoms, "all": self._hand_geoms, "fingers": np.flatnonzero(self.kind == 1),
                 "palm": np.flatnonzero(self.kind == 2), "wrist": np.flatnonzero(self.kind == 3)}
        self._parts = {name: [(t, g[m.geom_type[g] == t]) for t in self._types if np.any(m.geom_type[g] == t)]
                       for name, g in parts.items()}
        # contact classes: the geom kinds, the table 5 and the floor 6 (contacts() reads pairs of them)
        self._ckind = self.kind.astype(np.int64)
        self._ckind[self._table], self._ckind[self._floor] = 5, 6
        self._on_hand = in_hand[gb]  # distal to the F/T: what its reading includes (the RBO's wrist plate too)
        strip = lambda n: n[len(HAND_PREFIX):] if n.startswith(HAND_PREFIX) else n  # noqa: E731
        self.sites = {strip(mj.mj_id2name(m, mj.mjtObj.mjOBJ_SITE, i)): i for i in range(m.nsite)}
        self.actuators = [strip(mj.mj_id2name(m, mj.mjtObj.mjOBJ_ACTUATOR, i)) for i in range(m.nu)]
        self._ft_force = int(m.sensor_adr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_SENSOR, "ft_force")])
        self._ft_torque = int(m.sensor_adr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_SENSOR, "ft_torque")])
        if self.delays is None or len(self.delays) != m.nu:
            self.delays = np.zeros(m.nu)
        self._commanded = np.zeros(m.nu)
        self._pending: list[tuple[float, int, float]] = []
        self._carry = 0.0
        K = self._intrinsics()
        pose = look_down_pose(self.o.camera_x, self.o.camera_y, self.o.camera_height, np.radians(self.o.camera_yaw_deg))
        self.depth_camera = DepthCamera(m, self.data, K, pose, noise=self.o.depth_noise, max_range=self.o.max_range,
                                        rng=self.camera_rng)
        self._park()
        mj.mj_forward(m, self.data)

    def _intrinsics(self):
        from softlab_plugins.grasp_planning.camera import Intrinsics

        return Intrinsics.from_fov(self.o.image_width, self.o.image_height, self.o.fovy_deg)

    def _park(self) -> None:
        d = self.data
        park = np.asarray(self.o.park_position, float)
        q = np.array([1.0, 0.0, 0.0, 0.0])
        d.mocap_pos[self._mocap] = park
        d.mocap_quat[self._mocap] = q
        d.qpos[self._wr_q:self._wr_q + 3] = park
        d.qpos[self._wr_q + 3:self._wr_q + 7] = q

    # -- trials ----------------------------------------------------------------------------------------
    def reset(self, object_name: str | None = None, rng: np.random.Generator | None = None) -> dict:
        """A new trial: ``object_name`` (Table 1.1, snake_case) at a seeded random pose on the table, hand
        open, wrist parked; the object is left to settle (``settle_s``). Returns the placement drawn."""
        mj = self._mj
        self.load(object_name or self.object_name)
        rng = rng if rng is not None else np.random.default_rng(0)
        m, d = self.model, self.data
        mj.mj_resetData(m, d)
        self._pending.clear()
        self._commanded[:] = 0.0
        self._carry = 0.0
        self.time = 0.0
        r = float(self.o.object_region)
        cx, cy = self.o.object_center
        x, y = cx + rng.uniform(-r, r), cy + rng.uniform(-r, r)
        yaw = float(rng.uniform(-np.pi, np.pi))
        self.camera_rng = np.random.default_rng(rng.integers(0, 2**63))
        self.depth_camera.rng = self.camera_rng
        self.trial_seed = int(rng.integers(0, 2**63))
        z = self.spec.extent[2] / 2 + 0.001
        d.qpos[self._obj_q:self._obj_q + 3] = (x, y, z)
        d.qpos[self._obj_q + 3:self._obj_q + 7] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
        self._park()
        mj.mj_forward(m, d)
        n = int(round(self.o.settle_s / m.opt.timestep))
        for _ in range(n):
            mj.mj_step(m, d)
        self.time = 0.0
        return {"object": self.object_name, "x": x, "y": y, "yaw": yaw}

    def set_object_pose(self, pos, quat) -> None:
        """Put the object at ``pos``/``quat`` at rest (tests, scripted scenes)."""
        p, q = _vec(pos, 3, "object position"), _vec(quat, 4, "object quaternion")
        d = self.data
        d.qpos[self._obj_q:self._obj_q + 3] = p
        d.qpos[self._obj_q + 3:self._obj_q + 7] = q / np.linalg.norm(q)
        d.qvel[self._obj_v:self._obj_v + 6] = 0.0
        self._mj.mj_forward(self.model, d)

    # -- the wrist -------------------------------------------------------------------------------------
    def set_wrist_target(self, pos, quat) -> None:
        """Where the wrist goes (m, w x y z): the mocap target the wrist body is welded to."""
        p, q = _vec(pos, 3, "wrist position"), _vec(quat, 4, "wrist quaternion")
        n = float(np.linalg.norm(q))
        if not 0.5 < n < 2.0:
            raise SoftlabError(f"wrist quaternion {q.tolist()} is not a rotation (norm {n:.3g})")
        if np.any(np.abs(p) > 5.0):
            raise SoftlabError(f"wrist target {p.tolist()} is more than 5 m from the table")
        self.data.mocap_pos[self._mocap] = p
        self.data.mocap_quat[self._mocap] = q / n

    def teleport_wrist(self, pos, quat) -> None:
        """Target and wrist both at ``pos``/``quat``, at rest (the start of a scripted motion)."""
        self.set_wrist_target(pos, quat)
        d = self.data
        d.qpos[self._wr_q:self._wr_q + 3] = d.mocap_pos[self._mocap]
        d.qpos[self._wr_q + 3:self._wr_q + 7] = d.mocap_quat[self._mocap]
        d.qvel[self._wr_v:self._wr_v + 6] = 0.0
        self._mj.mj_forward(self.model, d)

    def wrist_target(self) -> tuple[np.ndarray, np.ndarray]:
        return self.data.mocap_pos[self._mocap].copy(), self.data.mocap_quat[self._mocap].copy()

    def wrist_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The wrist's pose now (m, w x y z): it lags the target by the weld's compliance."""
        return self.data.xpos[self._wrist].copy(), self.data.xquat[self._wrist].copy()

    def wrist_wrench(self) -> np.ndarray:
        """(Fx, Fy, Fz, Tx, Ty, Tz): the environment's load on the hand (N, N·m about the wrist origin), wrist frame."""
        d = self.data
        R = d.xmat[self._wrist].reshape(3, 3)
        n = d.ncon
        if n == 0:
            return np.zeros(6)
        con = d.contact
        g1, g2, efc = con.geom1[:n], con.geom2[:n], con.efc_address[:n]
        h1, h2 = self._on_hand[g1], self._on_hand[g2]
        idx = np.flatnonzero((h1 != h2) & (efc >= 0))
        if idx.size == 0:
            return np.zeros(6)
        # with elliptic cones (the scene's) mj_contactForce is efc_force[efc_address : efc_address + dim] in the
        # contact frame: gathered for all contacts at once (this runs every control tick)
        cols = np.arange(6)
        take = efc[idx][:, None] + cols
        f6 = np.where(cols < con.dim[idx][:, None], d.efc_force[np.minimum(take, d.nefc - 1)], 0.0)
        frame = con.frame[idx].reshape(-1, 3, 3)  # rows: normal (geom1 → geom2), two tangents
        sign = np.where(h1[idx], -1.0, 1.0)[:, None]  # the force is on geom2: the hand as geom1 gets the opposite
        f = np.einsum("nij,ni->nj", frame, f6[:, :3]) * sign
        t = np.einsum("nij,ni->nj", frame, f6[:, 3:]) * sign
        r = con.pos[idx] - d.xpos[self._wrist]
        torque = np.column_stack([r[:, 1] * f[:, 2] - r[:, 2] * f[:, 1], r[:, 2] * f[:, 0] - r[:, 0] * f[:, 2],
                                  r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]]) + t
        return np.concatenate([R.T @ f.sum(axis=0), R.T @ torque.sum(axis=0)])

    def ft_sensor(self) -> np.ndarray:
        """MuJoCo's force/torque sensor at the wrist (parent on hand, site frame, weight and inertia included)."""
        d = self.data
        return np.concatenate([d.sensordata[self._ft_force:self._ft_force + 3],
                               d.sensordata[self._ft_torque:self._ft_torque + 3]])

    # -- the hand --------------------------------------------------------------------------------------
    def set_closure(self, closure: Any) -> None:
        """The hand's input(s) in [0, 1]: one for all actuators or one each (the RBO Hand 2's 7 chambers, in
        the model's order), with the valves' delays (as simhand.MujocoHand)."""
        nu = self.model.nu
        u = np.broadcast_to(np.asarray(closure, float), (nu,)) if np.ndim(closure) == 0 else np.asarray(closure, float)
        if u.shape != (nu,):
            raise SoftlabError(f"{self.hand} takes 1 or {nu} closure inputs ({', '.join(self.actuators)}), "
                               f"got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise SoftlabError(f"closure inputs must be finite, got {u.tolist()}")
        u = np.clip(u, 0.0, 1.0)
        for i, v in enumerate(u):
            if v == self._commanded[i]:
                continue  # a control loop repeats its command every tick: that must not restart a valve's delay
            self._commanded[i] = v
            if self.delays[i] > 0:
                self._pending.append((self.time + float(self.delays[i]), i, float(v)))
            else:
                self.data.ctrl[i] = v

    def closure(self) -> np.ndarray | float:
        act = np.clip(self.data.act.copy(), 0.0, 1.0) if self.model.na else self.data.ctrl.copy()
        return float(act[0]) if self.model.nu == 1 else act

    def open_hand(self) -> None:
        """Remove all actuation (the hand's safe state)."""
        self._pending.clear()
        self.data.ctrl[:] = 0.0
        self._commanded[:] = 0.0

    def reference_points(self, names: list[str] | None = None) -> dict[str, np.ndarray]:
        """World positions (m) of the hand model's sites (all, or the named ones)."""
        names = names or [n for n in self.sites if n != "ft"]
        return {n: self.data.site_xpos[self.sites[n]].copy() for n in names}

    # -- time ------------------------------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.time

    def step(self, dt: float) -> None:
        """Advance the physics by dt (s) in steps of the model's timestep; delayed inputs apply on time."""
        mj, m, d = self._mj, self.model, self.data
        h = m.opt.timestep
        self._carry += float(dt)
        while self._carry >= h - 1e-12:
            if self._pending:
                keep = []
                for p in self._pending:
                    if p[0] <= self.time + 1e-12:
                        d.ctrl[p[1]] = p[2]
                    else:
                        keep.append(p)
                self._pending = keep
            mj.mj_step(m, d)
            self.time += h
            self._carry -= h

    # -- queries for the judge -------------------------------------------------------------------------
    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        return self.data.xpos[self._object].copy(), self.data.xquat[self._object].copy()

    def object_lowest_point(self) -> float:
        """z (m) of the object's lowest point."""
        return self._lowest("object")

    def _lowest(self, part: str) -> float:
        """z (m) of the lowest point of a part's geoms (support functions along −z, vectorised per geom type)."""
        m, d = self.model, self.data
        box, sphere, capsule, cylinder, ellipsoid = self._types
        low = np.inf
        for t, g in self._parts[part]:
            z = d.geom_xpos[g, 2]
            size = m.geom_size[g]
            if t == sphere:
                reach = size[:, 0]
            else:
                Rz = d.geom_xmat[g, 6:9]  # the world z axis in each geom's frame (the matrix's last row)
                if t == box:
                    reach = (np.abs(Rz) * size).sum(axis=1)
                elif t == ellipsoid:
                    reach = np.sqrt(((Rz * size) ** 2).sum(axis=1))
                else:
                    c = np.abs(Rz[:, 2])
                    side = np.sqrt(np.maximum(0.0, 1 - c * c)) if t == cylinder else 1.0  # a capsule's cap: r
                    reach = c * size[:, 1] + size[:, 0] * side
            low = min(low, float(np.min(z - reach)))
        return low

    def object_height_above_table(self) -> float:
        """Height (m) of the object's lowest point above the table top (negative once it fell off)."""
        return self.object_lowest_point()

    def object_in_hand_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The object's pose in the wrist frame (m, w x y z)."""
        d = self.data
        R = d.xmat[self._wrist].reshape(3, 3)
        p = R.T @ (d.xpos[self._object] - d.xpos[self._wrist])
        qw = d.xquat[self._wrist]
        q = quat_mul(np.array([qw[0], -qw[1], -qw[2], -qw[3]]), d.xquat[self._object])
        return p, q * (1.0 if q[0] >= 0 else -1.0)

    def object_on_table_surface(self) -> bool:
        """False once the object fell off the table: its centre is not over the top, or it is below it."""
        p = self.data.xpos[self._object]
        hx, hy = self.o.table_size[0] / 2, self.o.table_size[1] / 2
        return bool(abs(p[0]) <= hx and abs(p[1]) <= hy and self.object_lowest_point() > -0.005)

    def contacts(self) -> dict[str, bool]:
        """What touches what now: ``hand_table`` (any hand geom, palm and fingers), ``fingers_table``,
        ``palm_table``, ``wrist_table`` (the wrist base: F/T cylinder, the RBO's wrist plate),
        ``fingers_object``, ``palm_object``, ``wrist_object``, ``hand_object`` (any of those three),
        ``object_table``, ``object_floor`` and ``object_on_table_surface``."""
        d = self.data
        n = d.ncon
        k1, k2 = self._ckind[d.contact.geom1[:n]], self._ckind[d.contact.geom2[:n]]
        pairs = set((np.minimum(k1, k2) * 8 + np.maximum(k1, k2)).tolist())  # unordered pairs of classes
        out = {}
        for code, part in ((1, "fingers"), (2, "palm"), (3, "wrist")):
            out[f"{part}_table"] = code * 8 + 5 in pairs
            out[f"{part}_object"] = code * 8 + 4 in pairs
        out["object_table"] = 4 * 8 + 5 in pairs
        out["object_floor"] = 4 * 8 + 6 in pairs
        out["hand_table"] = out["fingers_table"] or out["palm_table"]
        out["hand_object"] = out["fingers_object"] or out["palm_object"] or out["wrist_object"]
        out["object_on_table_surface"] = self.object_on_table_surface()
        return out

    def hand_lowest_point(self, part: str = "all") -> float:
        """z (m) of the lowest point of the hand's geoms: ``all`` (hand and wrist base), ``fingers``, ``palm``
        or ``wrist`` (the wrist base: F/T cylinder, RBO wrist plate)."""
        if part not in ("all", "fingers", "palm", "wrist") or not self._parts[part]:
            raise SoftlabError(f"the hand has no part '{part}' (all, fingers, palm, wrist)")
        return self._lowest(part)

    def hand_mass(self) -> float:
        """kg of the hand model (the palm's subtree)."""
        return float(self.model.body_subtreemass[self._palm])


def _vec(x, n: int, what: str) -> np.ndarray:
    try:
        v = np.asarray(x, float).reshape(-1)
    except (TypeError, ValueError):
        raise SoftlabError(f"{what} must be {n} numbers, got {x!r}") from None
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise SoftlabError(f"{what} must be {n} finite numbers, got {x!r}")
    return v

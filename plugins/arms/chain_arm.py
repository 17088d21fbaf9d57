"""What the ``sawyer`` and ``lbr_iiwa`` arm plugins share: options, the plugin base and the sim backend.

Both arms meet one interface (pose = wrist position (m) and quaternion (w x
y z) in the world frame, the table's):

- ``reachable(pos, quat) -> str | None``: None when an IK solution inside the
  joint limits exists, else the reason;
- ``move_to(pos, quat, *, speed=None) -> str | None``: starts a straight
  Cartesian move (:mod:`softlab_plugins.arms.cartesian`) after checking the
  IK along the path; returns the reason instead of moving when the arm cannot
  follow it (an unreachable grasp is an outcome, never an exception). A
  non-finite or malformed pose or speed is a ``DeviceFault(kind="command")``.
- ``moving()``, ``stop()`` (brake on the path and hold), ``pose()``,
  ``joints()``, ``safe_state()`` (= stop), ``close()``.

The sim backend (:class:`SimChainArm`) is stepped by the world (the world's
``attach(device)``, then ``device.step(dt)`` every step) and writes the
wrist's pose into the world's ``sim.set_wrist_target(pos, quat)``: in
simulation the wrist is a mocap body that follows the arm's Cartesian
trajectory exactly (no arm links, no joint dynamics, no arm collisions; the
joints are solved on demand for ``joints()``). After each ``reset()`` the arm
takes up the world's parked wrist pose (``sim.wrist_pose()``) when it can
reach it, so the wrist never jumps; else it goes to its home configuration.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, field_validator

from softlab.lazyimport import module
from softlab.errors import DeviceFault, SoftlabError
from softlab.hardware.interfaces import DevicePlugin
from softlab_plugins.arms.cartesian import CartesianLimits, CartesianMove, check_path
from softlab_plugins.arms.chain import Chain, base_transform, check_pose, load_spec, transform
from softlab_plugins.simworld import need_sim

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

Coord = Annotated[float, Field(ge=-5.0, le=5.0, allow_inf_nan=False)]
Offset = Annotated[float, Field(ge=-0.5, le=0.5, allow_inf_nan=False)]
Unit = Annotated[float, Field(ge=-1.0, le=1.0, allow_inf_nan=False)]
Angle = Annotated[float, Field(ge=-2 * math.pi, le=2 * math.pi, allow_inf_nan=False)]

#: what both arms declare to the limit guard (softlab.hardware.limits): commands and read-only queries
COMMANDS = {"move_to": None, "stop": None}
QUERIES = frozenset({"reachable", "moving", "joints"})


class ArmOptions(BaseModel):
    """Options both arms share: where the base stands, the hand mount, the Cartesian limits."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    base_pos: tuple[Coord, Coord, Coord] = Field((-0.6, 0.0, 0.0),
                                                 description="m, the arm's base in the world (table-top centre) frame")
    base_yaw: Angle = Field(0.0, description="rad, the base's turn about the world's z (0: the arm faces +x)")
    wrist_pos: tuple[Offset, Offset, Offset] = Field((0.0, 0.0, 0.0),
                                                     description="m, the wrist (hand mount) in the flange frame")
    wrist_quat: tuple[Unit, Unit, Unit, Unit] = Field((1.0, 0.0, 0.0, 0.0),
                                                      description="the wrist's orientation in the flange frame (w x y z)")
    max_speed: float = Field(0.25, gt=0, le=1.5, description="m/s, the wrist's top speed on a straight move")
    max_acceleration: float = Field(1.0, gt=0, le=10.0, description="m/s²")
    max_jerk: float = Field(10.0, gt=0, le=1000.0, description="m/s³")
    max_angular_speed: float = Field(1.0, gt=0, le=4.0, description="rad/s")
    max_angular_acceleration: float = Field(4.0, gt=0, le=40.0, description="rad/s²")
    max_angular_jerk: float = Field(40.0, gt=0, le=4000.0, description="rad/s³")
    home: list[Angle] | None = Field(None, description="rad, the home configuration (default: the data file's)")
    path_step: float = Field(0.01, ge=0.001, le=0.1, description="m, IK check every path_step along a move")

    @field_validator("wrist_quat")
    @classmethod
    def _unit(cls, q):
        n = math.sqrt(sum(x * x for x in q))
        if not 0.9 <= n <= 1.1:
            raise ValueError(f"wrist_quat {list(q)} is not a unit quaternion (norm {n:.3g})")
        return q

    @field_validator("home")
    @classmethod
    def _home_inside_the_limits(cls, home):
        arm = getattr(cls, "ARM", None)
        if home is not None and arm:
            spec = load_spec(arm)
            h = np.array(home, float)
            if h.shape != (len(spec.joints),) or ((h < spec.lower) | (h > spec.upper)).any():
                raise ValueError(f"home must be {len(spec.joints)} joint angles inside the limits "
                                 f"{np.round(spec.lower, 4).tolist()} .. {np.round(spec.upper, 4).tolist()} rad "
                                 f"(devices/arms/{spec.file.rsplit('/', 1)[-1]})")
        return home

    def limits(self) -> CartesianLimits:
        return CartesianLimits(self.max_speed, self.max_acceleration, self.max_jerk, self.max_angular_speed,
                               self.max_angular_acceleration, self.max_angular_jerk)


def make_chain(arm: str, o: ArmOptions, device: str) -> Chain:
    """The arm's Chain placed by the options (base, wrist mount, home checked against the limits)."""
    chain = Chain(load_spec(arm), base_transform(o.base_pos, o.base_yaw), transform(o.wrist_pos, o.wrist_quat))
    if o.home is not None:
        home = np.array(o.home, float)
        if home.shape != (chain.n,) or not chain.within_limits(home):
            raise SoftlabError(f"{device}: home must be {chain.n} joint angles inside the limits "
                               f"{np.round(chain.lower, 4).tolist()} .. {np.round(chain.upper, 4).tolist()}",
                               hint="fix the rig's home option or leave it out (the data file's home)")
        chain.home = home
    return chain


def check_speed(speed: Any, device: str) -> float | None:
    if speed is None:
        return None
    if isinstance(speed, bool) or not isinstance(speed, (int, float, np.floating, np.integer)) \
            or not math.isfinite(float(speed)) or float(speed) <= 0:
        raise DeviceFault(f"{device}: speed must be a finite number > 0 (m/s) or None, got {speed!r}",
                          device=device, kind="command")
    return float(speed)


class SimChainArm:
    """An arm in a simulated world: the wrist follows straight Cartesian moves; stepped by the world."""

    COMMANDS = COMMANDS
    QUERIES = QUERIES

    def __init__(self, chain: Chain, options: ArmOptions, sim: Any, device: str):
        self.chain, self.o, self.sim, self.device = chain, options, sim, device
        self.t = 0.0
        self.reset()

    # -- driven by the world ------------------------------------------------------------------
    def reset(self) -> None:
        self._q = self.chain.home.copy()
        self._pos, self._quat = self.chain.pose(self._q)
        self._move: CartesianMove | None = None
        self._synced = False

    def _sync(self) -> None:
        """Take up the world's wrist pose when reachable (the world parks the wrist at its reset)."""
        self._synced = True
        wp = getattr(self.sim, "wrist_pose", None)
        if not callable(wp):
            return
        try:
            p, q = check_pose(*wp(), self.device)
        except (DeviceFault, TypeError, ValueError):
            return
        sol, _ = self.chain.ik(transform(p, q), self.chain.home)
        if sol is not None:
            self._q, self._pos, self._quat = sol, p, q

    def step(self, dt: float) -> None:
        if not self._synced:
            self._sync()
        self.t += dt
        m = self._move
        if m is not None:
            tm = self.t - self._t0
            self._pos, self._quat = m.at(tm)
            if m.done(tm):
                self._move = None
        self.sim.set_wrist_target(self._pos.copy(), self._quat.copy())

    # -- the interface ------------------------------------------------------------------------
    def reachable(self, pos: Any, quat: Any) -> str | None:
        return self.chain.reachable(pos, quat, seed=self.joints())

    def move_to(self, pos: Any, quat: Any, *, speed: Any = None) -> str | None:
        if not self._synced:  # a move before the first step starts from the world's wrist, not from home
            self._sync()
        p, q = check_pose(pos, quat, self.device)
        v = check_speed(speed, self.device)
        q_now = self.joints()
        why = self.chain.ik(transform(p, q), q_now)[1]
        if why is not None:
            return f"unreachable: {why}"
        # a new move replaces the current one and starts from rest at the current pose
        move = CartesianMove(self._pos, self._quat, p, q, self.o.limits(), v)
        qs, us, why = check_path(self.chain, move, q_now, step_m=self.o.path_step)
        if why is not None:
            return why
        self._move, self._t0, self._path = move, self.t, (qs, us)
        return None

    def moving(self) -> bool:
        return self._move is not None and not self._move.done(self.t - self._t0)

    def stop(self) -> None:
        if self._move is not None:
            self._move.brake(self.t - self._t0)

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        if not self._synced:
            self._sync()
        return self._pos.copy(), self._quat.copy()

    def joints(self) -> np.ndarray:
        """The joint angles (rad) that put the wrist at its current pose (IK warm-started along the path)."""
        if not self._synced:
            self._sync()
        seed = self._q
        if self._move is not None:
            qs, us = self._path
            u = self._move.phase(self.t - self._t0)[0]
            seed = np.array([np.interp(u, us, qs[:, i]) for i in range(self.chain.n)])
        sol, _ = self.chain.ik(transform(self._pos, self._quat), seed, restarts=2)
        if sol is not None:
            self._q = sol
        return self._q.copy()

    def safe_state(self) -> None:
        try:
            self.stop()
        except Exception:  # never raises: the way to safety must not fail
            pass

    def close(self) -> None:
        self.safe_state()


class ChainArmPlugin(DevicePlugin):
    """Base of the sawyer and lbr_iiwa plugins: ``arm`` names the data file, ``real`` builds the robot link."""

    kind = "arm"
    arm = ""
    backends = ("sim", "real")

    @classmethod
    def build(cls, options: BaseModel, backend: str, world: Any | None, role: str):
        o = cls.options_from(options)
        chain = make_chain(cls.arm, o, cls.name)
        if backend == "sim":
            sim = need_sim(world, cls.name)
            if not callable(getattr(sim, "set_wrist_target", None)):
                raise SoftlabError(f"the sim backend of '{cls.name}' needs a world with a wrist to move "
                                   "(its sim has no set_wrist_target)",
                                   hint="use the tabletop world: `world: {plugin: tabletop}`")
            arm = SimChainArm(chain, o, sim, cls.name)
            if callable(getattr(world, "attach", None)):
                world.attach(arm)
            return arm
        if backend == "real":
            return cls.real(chain, o)
        raise SoftlabError(f"{cls.name} has no backend '{backend}'", hint="use sim or real")

    @classmethod
    def real(cls, chain: Chain, options: Any):
        raise NotImplementedError

    @classmethod
    def endpoints(cls, options: BaseModel):
        from urllib.parse import urlsplit

        from softlab.hardware.interfaces import Endpoint

        u = urlsplit(cls.options_from(options).real.url)
        return [Endpoint("tcp", u.hostname or "", u.port or (443 if u.scheme == "wss" else 80), "rosbridge websocket")]

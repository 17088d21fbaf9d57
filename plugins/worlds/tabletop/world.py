"""The ``tabletop`` world plugin (thesis ch. 1, §1.3): the scene of :mod:`.scene` behind softlab's World API.

The world owns a :class:`.scene.TabletopSim` as ``sim`` (what the shared devices' sim backends find
through ``softlab_plugins.simworld.need_sim``: the arm writes ``sim.set_wrist_target``, the F/T
reads ``sim.wrist_wrench``, the depth camera ``sim.depth_camera``). ``attach(device)``:

- a simulated hand (the ``pisa_iit_softhand`` / ``rbo_hand2`` device plugins' sim backend, a
  ``MujocoHand``) is bound to the scene's hand: its ``set_closure``/``closure``/``safe_state`` act on
  the hand in the scene, and its own free-space model is no longer stepped. When the rig's hand or
  side differs from the world's options, the scene is rebuilt with the rig's (the rig is what is
  mounted); the RBO Hand 2's valve delays come with it;
- any other device with a ``step(dt)`` (the arms' sim backends) is stepped before the physics,
  every control cycle.

``reset(trial, participant)`` draws the trial's object pose from the trial's seed; the object is
the trial's level ``object`` when the protocol has one, else the option ``object``. Levels named
like an option set it for that trial (``finger_table_friction``, ``depth_noise`` ...); the scene is
rebuilt when one changes. Every option is bounded and finite (checked when the protocol loads).
"""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from softlab.lazyimport import module
from softlab.api import World
from softlab.errors import SoftlabError, did_you_mean

from .objects import OBJECTS

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy


class TabletopOptions(BaseModel):
    """Options of the ``tabletop`` world (levels of the same names set them per trial)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    hand: Literal["pisa_iit_softhand", "rbo_hand2"] = Field("pisa_iit_softhand", description="the hand in the scene "
                                                            "(an attached hand device replaces it)")
    side: Literal["right", "left"] = Field("right", description="right or left hand (the RBO Hand 2 is right only)")
    object: str = Field("chips_can", description="Table 1.1 object (snake_case) when the trial has no `object` level")
    finger_table_friction: float = Field(0.5, ge=0.05, le=2.0, description="sliding friction of the hand on the table")
    object_friction: float = Field(0.5, ge=0.05, le=2.0, description="sliding friction of the object on the table")
    hand_object_friction: float = Field(1.0, ge=0.05, le=2.0, description="sliding friction of the hand's skin on "
                                        "the object")
    table_size: tuple[float, float] = Field((1.0, 0.8), description="m, the table top's length (x) and width (y)")
    object_region: float = Field(0.08, ge=0.0, le=0.3, description="m, half side of the square of object centres")
    object_center: tuple[float, float] = Field((0.0, 0.0), description="m, centre of that square on the table")
    camera_height: float = Field(0.60, ge=0.55, le=0.70, description="m above the table (§1.3.1: 55-70 cm)")
    camera_x: float = Field(0.0, ge=-0.5, le=0.5, description="m, camera position over the table")
    camera_y: float = Field(0.0, ge=-0.5, le=0.5, description="m, camera position over the table")
    camera_yaw_deg: float = Field(0.0, ge=-180, le=180, description="deg, image x from the world's x")
    image_width: int = Field(160, ge=16, le=1280, description="pixels")
    image_height: int = Field(120, ge=12, le=1024, description="pixels")
    fovy_deg: float = Field(45.0, ge=20, le=90, description="vertical field of view (the Xtion PRO Live's is 45°)")
    depth_noise: float = Field(0.001, ge=0.0, le=0.02, description="m, σ of the Gaussian depth noise")
    max_range: float = Field(3.0, ge=0.8, le=10.0, description="m, beyond this a pixel reads 0")
    timestep: float = Field(0.001, ge=0.0002, le=0.002, description="s, physics step")
    impratio: float = Field(10.0, ge=1.0, le=100.0, description="MuJoCo's frictional-to-normal impedance ratio "
                            "(elliptic cones: harder friction)")
    noslip_iterations: int = Field(3, ge=0, le=20, description="MuJoCo's noslip passes per step (0: off; creep "
                                   "out of a grasp under a steady load)")
    settle_s: float = Field(0.3, ge=0.0, le=3.0, description="s the object settles after it is placed")
    park_position: tuple[float, float, float] = Field((0.0, 0.35, 0.35), description="m, the wrist's parking "
                                                      "place above the table, out of the camera's view")

    @field_validator("object")
    @classmethod
    def _known_object(cls, v: str) -> str:
        if v not in OBJECTS:
            raise ValueError(f"unknown object {v!r}; " + (did_you_mean(v, OBJECTS) or f"one of {', '.join(OBJECTS)}"))
        return v

    @field_validator("table_size")
    @classmethod
    def _table(cls, v):
        if not all(math.isfinite(x) and 0.3 <= x <= 3.0 for x in v):
            raise ValueError("each side of the table must be 0.3-3 m")
        return v

    @field_validator("object_center")
    @classmethod
    def _centre(cls, v):
        if not all(math.isfinite(x) and abs(x) <= 1.0 for x in v):
            raise ValueError("the object region's centre must be within 1 m of the table's centre")
        return v

    @field_validator("park_position")
    @classmethod
    def _park(cls, v):
        if not all(math.isfinite(x) and abs(x) <= 2.0 for x in v) or not 0.1 <= v[2] <= 1.5:
            raise ValueError("the wrist's parking place must be within 2 m, 0.1-1.5 m above the table")
        return v

    @model_validator(mode="after")
    def _rbo_right(self):
        if self.hand == "rbo_hand2" and self.side != "right":
            raise ValueError("the RBO Hand 2 model is a right hand only")
        return self


class TabletopWorld(World):
    """Table, one Table 1.1 object, a wrist with a soft hand, wrist F/T, overhead depth camera (MuJoCo)."""

    name = "tabletop"
    summary = "ch. 1 tabletop: table, a Table 1.1 object, wrist + soft hand, F/T, ray-cast depth camera (MuJoCo)"
    Options = TabletopOptions
    bodies = ("object", "wrist")  # what the sim-only mocap_pose role may report

    def __init__(self, options: BaseModel | None = None, seed: int = 0):
        super().__init__(options, seed)
        from .scene import TabletopSim

        self.devices: list[Any] = []
        self.hands: list[Any] = []
        self.o = self.options
        self.sim = TabletopSim(self.o)

    # -- devices ---------------------------------------------------------------------------------------
    def attach(self, device: Any) -> None:
        if _is_sim_hand(device):
            self._bind_hand(device)
        elif callable(getattr(device, "step", None)):
            self.devices.append(device)

    def _bind_hand(self, hand: Any) -> None:
        name, side = hand.hand, getattr(hand, "side", "right") or "right"
        delays = np.asarray(getattr(hand, "delays", np.zeros(0)), float)
        if (name, side) != (self.o.hand, self.o.side) or not np.array_equal(delays, self.sim.delays):
            self.o = self.o.model_copy(update={"hand": name, "side": side})
            self.sim.configure(self.o, delays)  # the same object: devices built before the hand keep it
        sim = self.sim
        hand.set_closure = sim.set_closure
        hand.closure = sim.closure
        hand.safe_state = lambda: _quiet(sim.open_hand)
        hand.step = lambda dt: None  # the world steps the scene
        hand.reset = lambda: None
        hand.reference_points = sim.reference_points
        self.hands.append(hand)

    # -- trials ----------------------------------------------------------------------------------------
    def reset(self, trial: Any = None, participant: Any = None) -> None:
        levels = dict(getattr(trial, "levels", {}) or {})
        # the object is a level of its own (each compiled scene is kept); hand and side come from the rig
        over = {k: v for k, v in levels.items()
                if k in TabletopOptions.model_fields and k not in ("hand", "side", "object")}
        if over:
            try:
                o = TabletopOptions(**{**self.o.model_dump(), **over})
            except ValidationError as exc:
                why = "; ".join(f"{'.'.join(str(x) for x in e['loc'])}: {e['msg']}" for e in exc.errors())
                raise SoftlabError(f"trial levels {over} are not valid tabletop options: {why}") from None
            if o != self.o:
                self.o = o
                self.sim.configure(o, self.sim.delays)
        obj = str(levels.get("object", self.o.object))
        seed = int(getattr(trial, "seed", self.seed) or 0)
        self.sim.reset(obj, np.random.default_rng([seed & 0xFFFFFFFFFFFFFFFF, 0x7AB1E]))
        for d in self.devices:
            if callable(getattr(d, "reset", None)):
                d.reset()

    def step(self, dt: float) -> None:
        for d in self.devices:
            d.step(dt)
        self.sim.step(dt)

    def body_pose(self, name: str) -> np.ndarray:
        """4×4 pose (m) of ``object`` or ``wrist`` (for the mocap_pose role)."""
        if name == "object":
            p, q = self.sim.object_pose()
        elif name == "wrist":
            p, q = self.sim.wrist_pose()
        else:
            raise KeyError(f"the tabletop world tracks {self.bodies}, not {name!r}")
        from .objects import quat_to_mat

        T = np.eye(4)
        T[:3, :3] = quat_to_mat(q)
        T[:3, 3] = p
        return T


def _is_sim_hand(device: Any) -> bool:
    return (hasattr(device, "hand") and callable(getattr(device, "set_closure", None))
            and hasattr(device, "model") and hasattr(device, "data"))


def _quiet(fn) -> None:
    try:
        fn()
    except Exception:  # a safe state must never raise
        pass

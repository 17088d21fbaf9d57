"""Simulated hands (the ``sim`` backends of the hand device plugins) and the free-space world that steps them.

A :class:`MujocoHand` owns one hand model (MJCF of ``devices/hands``) and
meets softlab.hardware.interfaces.Hand: ``set_closure`` commands the
input(s) in [0, 1], ``closure`` reads the actuators' state (the motor's or
the chambers' filtered input), ``safe_state`` removes all actuation (motor
off, chambers vented: no stored energy, the hand relaxes open). Physics
advance only through ``step(dt)`` — the run's world calls it (the virtual
clock steps the world), so nothing here reads the time.

:class:`FreeSpaceWorld` is the world for rigs whose only simulated device is
a hand: it steps every attached device. Other worlds may do the same by
offering ``attach(device)``; a hand built without such a world is stepped by
whoever holds it.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from softlab.lazyimport import module
from softlab.api import World

from .simulate import hand_module, load_model

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy


class MujocoHand:
    """A hand model in MuJoCo. ``delays`` (actuator -> s) postpone each actuator's new input (valves)."""

    # beyond the Hand interface: reset/step drive the physics (commands), reference_points reads
    COMMANDS = {"reset": None, "step": None}
    QUERIES = ("reference_points",)

    def __init__(self, hand: str, side: str | None = None, delays: dict[str, float] | None = None):
        import mujoco

        self._mj = mujoco
        self.hand = hand
        self.side = side or "right"
        self.model = load_model(hand, side)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)
        self.actuators = [mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(self.model.nu)]
        self.delays = np.array([(delays or {}).get(a, 0.0) for a in self.actuators])
        self.t = 0.0
        self._pending: list[tuple[float, int, float]] = []  # (apply at, actuator, value)
        self._commanded = np.zeros(self.model.nu)
        self._carry = 0.0
        self.closed = False
        self.sites = {mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_SITE, i): i for i in range(self.model.nsite)}

    # -- Hand protocol ------------------------------------------------------
    def set_closure(self, closure: Any) -> None:
        u = np.broadcast_to(np.asarray(closure, float), (self.model.nu,)) if np.ndim(closure) == 0 else np.asarray(closure, float)
        if u.shape != (self.model.nu,):
            raise ValueError(f"{self.hand} takes 1 or {self.model.nu} closure inputs ({', '.join(self.actuators)}), got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise ValueError("closure inputs must be finite")
        u = np.clip(u, 0.0, 1.0)
        for i, v in enumerate(u):
            if v == self._commanded[i]:
                continue  # repeating a command (a control loop does, every tick) must not restart a valve's delay
            self._commanded[i] = v
            if self.delays[i] > 0:
                self._pending.append((self.t + self.delays[i], i, float(v)))
            else:
                self.data.ctrl[i] = v

    def closure(self) -> np.ndarray | float:
        act = np.clip(self.data.act.copy(), 0.0, 1.0) if self.model.na else self.data.ctrl.copy()
        return float(act[0]) if self.model.nu == 1 else act

    def safe_state(self) -> None:
        try:
            self._pending.clear()
            self.data.ctrl[:] = 0.0
            self._commanded[:] = 0.0
        except Exception:  # must never raise
            pass

    def close(self) -> None:
        self.safe_state()
        self.closed = True

    # -- simulation ---------------------------------------------------------
    def reset(self) -> None:
        """Back to the open hand at rest (a new trial)."""
        self._mj.mj_resetData(self.model, self.data)
        self._mj.mj_forward(self.model, self.data)
        self._pending.clear()
        self._commanded[:] = 0.0
        self._carry = 0.0
        self.t = 0.0

    def step(self, dt: float) -> None:
        """Advance the physics by dt (s), applying delayed inputs when their time comes."""
        h = self.model.opt.timestep
        self._carry += dt
        while self._carry >= h - 1e-12:
            if self._pending:
                due = [p for p in self._pending if p[0] <= self.t + 1e-12]
                for p in due:
                    self.data.ctrl[p[1]] = p[2]
                self._pending = [p for p in self._pending if p[0] > self.t + 1e-12]
            self._mj.mj_step(self.model, self.data)
            self.t += h
            self._carry -= h

    def reference_points(self, names: list[str] | None = None) -> dict[str, np.ndarray]:
        """Positions (m, wrist frame) of the model's sites (all, or the named ones)."""
        names = names or list(self.sites)
        return {n: self.data.site_xpos[self.sites[n]].copy() for n in names}


def hand_delays(hand: str) -> dict[str, float]:
    return dict(getattr(hand_module(hand), "DELAYS", {}))


class FreeSpaceWorld(World):
    """A hand closing in free space: steps every attached simulated hand (no objects, no gravity)."""

    name = "hand_free_space"
    summary = "Free space for simulated hands: steps the attached hand models (MuJoCo)."

    class Options(BaseModel):
        """No options beyond the hands' own."""

        model_config = ConfigDict(extra="forbid")
        note: str = Field("", description="free text, shown with the run")

    def __init__(self, options: BaseModel | None = None, seed: int = 0):
        super().__init__(options, seed)
        self.devices: list[Any] = []

    def attach(self, device: Any) -> None:
        self.devices.append(device)

    def reset(self, trial: Any, participant: Any) -> None:
        for d in self.devices:
            if callable(getattr(d, "reset", None)):
                d.reset()
            else:
                d.safe_state()

    def step(self, dt: float) -> None:
        for d in self.devices:
            d.step(dt)

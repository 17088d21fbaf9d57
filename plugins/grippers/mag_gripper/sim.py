"""The Mag-Gripper's ``sim`` backend: the firmware's state machine over the harness's plant model, in Python.

The same plant as ``devices/mag_gripper/sim/harness.c`` (PQ12 first-order
velocity servo, linear linkage, FSR on a divider) and the same state machine,
duty limit and contact debounce as the firmware, stepped per millisecond.
It is what a simulated world drives:

- ``step(dt)``: advance the gripper by ``dt`` seconds (whole milliseconds);
- ``set_contact_force(newtons)``: the force on the FSR (the world's contact);
- ``stroke`` (0..1), ``magnet_on``, ``opening()``: what the world reads to pose
  the jaws and apply the magnet's pull;
- ``stepper``: set it to a callable ``f(dt)`` that steps the whole world (and
  this gripper with it) so that ``wait_contact`` waits in world time.

No serial link, so no heartbeat watchdog: a sim run's faults come from the
fault injectors. Tests hold it to the firmware's behaviour in simavr.
"""

from __future__ import annotations

import math
from typing import Callable

from softlab.errors import DeviceFault

from . import linkage as lk
from .gripper import MagGripperBase
from .protocol import FLAG_DUTY, Telemetry

V_MAX, TAU, TAU_BRAKE = 0.75, 0.008, 0.002  # stroke/s, s, s (harness.c)
DEADBAND_START, DEADBAND_STOP = 16, 6
CONTACT_SAMPLES = 3
DUTY_MAX_MS = 15000


class SimMagGripper(MagGripperBase):
    """The Mag-Gripper's plant and firmware logic, stepped by a world (or by ``wait_contact`` on its own)."""

    def __init__(self, threshold: int = 300, duty_ms: int = DUTY_MAX_MS):
        self.stroke, self._v, self.force = 0.5, 0.0, 0.0
        self._state, self._target = "IDLE", lk.POT_HALF
        self._motor = 0
        self._magnet_request = False
        self.magnet_on = False
        self._heat, self._flags = 0, 0
        self.threshold, self.duty_ms = int(threshold), int(duty_ms)
        self._contact, self._pre_ms, self._pre_timeout, self.t_ms = 0, 0, 0, 0
        self._events: list[tuple[int, str, int]] = []
        self.stepper: Callable[[float], None] | None = None

    # -- what the world drives -----------------------------------------------------------------
    def set_contact_force(self, newtons: float) -> None:
        f = float(newtons)
        if not 0.0 <= f <= 1000.0:
            raise DeviceFault(f"contact force {f!r} N outside [0, 1000] N", device=self.name, kind="reading")
        self.force = f

    def step(self, dt: float) -> None:
        n = int(round(float(dt) * 1000))
        for _ in range(max(0, n)):
            self._tick()

    def pot(self) -> int:
        return int(round(lk.POT_LO + (lk.POT_HI - lk.POT_LO) * self.stroke))

    def fsr_counts(self) -> int:
        return int(round(1023.0 * self.force / (self.force + 1.0)))

    def _event(self, name: str, arg: int) -> None:
        self._events.append((self.t_ms, name, int(arg)))

    def _enter(self, state: str) -> None:
        self._state, self._contact = state, 0
        if state == "IDLE":
            self._magnet_request, self._target = False, self.pot()
        elif state == "PRE":
            self._target, self._pre_ms = lk.POT_OPEN, self.t_ms
        elif state == "GRASP":
            self._magnet_request, self._target = False, lk.POT_CLOSED
        elif state == "REL":
            self._magnet_request, self._target = False, lk.POT_HALF

    def _tick(self) -> None:
        self.t_ms += 1
        # plant (the harness's, one ms)
        vcmd, tau = V_MAX * self._motor, TAU
        self._v += (vcmd - self._v) * (0.001 / (tau + 0.001))
        self.stroke = min(1.0, max(0.0, self.stroke + self._v * 0.001))
        if self.stroke in (0.0, 1.0):
            self._v = 0.0
        pos, fsr = self.pot(), self.fsr_counts()
        # firmware (main.c: control())
        if self._state == "PRE":
            self._contact = self._contact + 1 if fsr >= self.threshold else 0
            if self._contact >= CONTACT_SAMPLES:
                self._event("CONTACT", fsr)
                self._enter("GRASP")
            elif self._pre_timeout and self.t_ms - self._pre_ms >= self._pre_timeout:
                self._event("TIMEOUT", self.t_ms - self._pre_ms)
                self._enter("IDLE")
        if self.magnet_on:
            self._heat = min(0xFFFF, self._heat + 1)
        elif self._heat:
            self._heat -= 1
        if self._heat >= self.duty_ms and not self._flags & FLAG_DUTY:
            self._flags |= FLAG_DUTY
            self._event("DUTY", self._heat)
        if self._flags & FLAG_DUTY and self._heat <= self.duty_ms // 2:
            self._flags &= ~FLAG_DUTY
        self.magnet_on = self._magnet_request and not self._flags & FLAG_DUTY
        err = self._target - pos
        d = self._motor
        if d == 0:
            d = 1 if err > DEADBAND_START else -1 if err < -DEADBAND_START else 0
        elif (d > 0 and err <= DEADBAND_STOP) or (d < 0 and err >= -DEADBAND_STOP):
            d = 0
        self._motor = d

    # -- the shared API ----------------------------------------------------------------------
    def _send(self, cmd: str, *args: int) -> tuple[str, ...]:
        st = self._state
        if cmd == "PRE":
            if st == "GRASP":
                raise DeviceFault("pre_grasp refused while grasping: release first", device=self.name, kind="nak")
            self._pre_timeout, self._magnet_request = int(args[0]), bool(args[1])
            self._enter("PRE")
        elif cmd == "GRASP":
            if st not in ("PRE", "IDLE"):
                raise DeviceFault(f"grasp refused in {st}", device=self.name, kind="nak")
            self._enter("GRASP")
        elif cmd == "REL":
            self._enter("REL")
        elif cmd == "IDLE":
            self._enter("IDLE")
        elif cmd == "POS":
            if st != "IDLE":
                raise DeviceFault(f"set_opening refused in {st}: only while idle", device=self.name, kind="nak")
            self._target = int(args[0])
        elif cmd == "MAG":
            if st != "PRE":
                raise DeviceFault("set_magnet only during pre-grasping", device=self.name, kind="nak")
            self._magnet_request = bool(args[0])
        elif cmd == "THR":
            self.threshold = int(args[0])
        elif cmd == "CFG":
            if args[0] == "DUTY":
                self.duty_ms = int(args[1])
        elif cmd == "CLR":
            if st == "FAULT":
                self._enter("IDLE")
        return ()

    def _status(self) -> Telemetry:
        return Telemetry(self.t_ms, self._state, self.pot(), self._target, self.fsr_counts(), self.magnet_on,
                         self._motor, self._heat, self._flags)

    def events(self) -> list[tuple[int, str, int]]:
        """(ms, name, argument) of the events so far (CONTACT, TIMEOUT, DUTY), as the firmware reports them."""
        return list(self._events)

    def wait_contact(self, timeout: float) -> bool:
        """Step until the FSR closes the jaws (True) or ``timeout`` s / the pre-grasp timeout pass (False)."""
        t = float(timeout)
        if not 0.0 <= t <= 600.0 or math.isnan(t):
            raise ValueError(f"timeout {t!r} s outside [0, 600] s")
        advance = self.stepper or self.step
        for _ in range(int(round(t * 1000))):
            if self._state != "PRE":
                break
            advance(0.001)
        return self._state == "GRASP"

    def safe_state(self) -> None:
        self._magnet_request = self.magnet_on = False
        self._motor = 0
        if self._state != "FAULT":
            self._state, self._target = "IDLE", self.pot()

    def close(self) -> None:
        self.safe_state()

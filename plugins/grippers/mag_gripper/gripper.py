"""The Mag-Gripper device as methods see it: the commands and queries both backends share.

``MagGripperBase`` holds what the ``sim`` (:mod:`.sim`) and ``real``
(:mod:`.real`) backends have in common: the Gripper interface
(``set_opening``/``opening``), the configuration commands (``pre_grasp``,
``grasp``, ``release``, ``idle``), the magnet, the FSR threshold, and the
declarations the core's guard proxies need (``COMMANDS`` with their limit
kinds, ``QUERIES``).
"""

from __future__ import annotations

from typing import Any

from .linkage import CONFIGURATIONS, counts_for_opening, opening_from_counts


class MagGripperBase:
    """Common API. Subclasses implement ``_send(cmd, *args)`` and ``_status()`` (a protocol.Telemetry)."""

    COMMANDS = {
        "pre_grasp": None,       # PRE[,timeout_ms[,magnet]]: magnet on, jaws open, FSR read
        "grasp": None,           # GRASP: close the jaws without waiting for the FSR (blind grasp)
        "release": None,         # REL: magnet off, jaws to half opening
        "idle": None,            # IDLE: magnet off, actuator holds
        "set_magnet": None,      # MAG,0|1 during pre-grasping (the "without magnet" experiment)
        "set_threshold": "nonnegative",  # THR,counts
        "clear_fault": None,     # CLR: FAULT -> IDLE
        "configure": None,       # CFG,HB|DUTY|TEL,value
    }
    QUERIES = frozenset({"state", "configuration", "fsr", "magnet", "status", "wait_contact", "events"})

    name = "mag_gripper"

    # -- Gripper interface ---------------------------------------------------------------------
    def set_opening(self, width: float) -> None:
        """Jaw opening (m) in the idle configuration: the actuator's position target through the linkage."""
        self._send("POS", counts_for_opening(width))

    def opening(self) -> float:
        """Measured jaw opening (m), from the potentiometer through the linkage."""
        return opening_from_counts(self._status().pos)

    # -- configurations ------------------------------------------------------------------------
    def pre_grasp(self, timeout: float = 0.0, magnet: bool = True) -> None:
        """Pre-grasping: magnet on (unless ``magnet`` is False), jaws fully open, FSR read.

        ``timeout`` (s, 0 = none, at most 60): with no contact by then the
        gripper goes idle, magnet off (the FSR never triggered).
        """
        t = float(timeout)
        if not 0.0 <= t <= 60.0:
            raise ValueError(f"pre-grasp timeout {t!r} s outside [0, 60] s")
        self._send("PRE", int(round(t * 1000)), 1 if magnet else 0)

    def grasp(self) -> None:
        self._send("GRASP")

    def release(self) -> None:
        self._send("REL")

    def idle(self) -> None:
        self._send("IDLE")

    def set_magnet(self, on: bool) -> None:
        self._send("MAG", 1 if on else 0)

    def set_threshold(self, counts: float) -> None:
        """FSR contact threshold (ADC counts, 1..1023)."""
        c = float(counts)
        if not 1.0 <= c <= 1023.0:
            raise ValueError(f"FSR threshold {c!r} counts outside [1, 1023]")
        self._send("THR", int(round(c)))

    def clear_fault(self) -> None:
        self._send("CLR")

    def configure(self, key: str, value: int) -> None:
        """CFG: HB (watchdog, 50..2000 ms), DUTY (the magnet's heat budget, 100..15000 ms: it can only
        tighten the firmware's), TEL (telemetry period, 0 = off or 10..1000 ms)."""
        limits = {"HB": (50, 2000), "DUTY": (100, 15000), "TEL": (0, 1000)}
        if key not in limits:
            raise ValueError(f"unknown setting {key!r}: HB, DUTY or TEL")
        v = float(value)
        lo, hi = limits[key]
        if not lo <= v <= hi or v != int(v):
            raise ValueError(f"{key} {value!r} outside {lo}..{hi} (whole ms)")
        self._send("CFG", key, int(v))

    # -- queries ---------------------------------------------------------------------------------
    def state(self) -> str:
        """The firmware's state: IDLE, PRE, GRASP, REL or FAULT."""
        return self._status().state

    def configuration(self) -> str:
        """The thesis's name of the state: idle, pre_grasping, grasping, release, fault."""
        return CONFIGURATIONS[self.state()]

    def fsr(self) -> int:
        """The FSR reading (ADC counts)."""
        return self._status().fsr

    def magnet(self) -> bool:
        """Whether the electromagnet is on (after the duty limit)."""
        return self._status().magnet

    def status(self) -> dict[str, Any]:
        s = self._status()
        return {"state": s.state, "opening": opening_from_counts(s.pos), "pos": s.pos, "target": s.target,
                "fsr": s.fsr, "magnet": s.magnet, "motor": s.motor, "heat_ms": s.heat, "flags": s.flags}

    def _send(self, cmd: str, *args: int) -> tuple[str, ...]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _status(self):  # pragma: no cover - abstract
        raise NotImplementedError

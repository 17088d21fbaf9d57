"""The simulated human hand device: a 20-DoF kinematic hand whose closure input drives a posture.

A human hand has no actuator to command: this device is a *model* that
methods (the FingerPen study's virtual writer, for instance) query. Closure
c ∈ [0, 1] interpolates the 20 joint angles linearly from the open hand
(q = 0) to the configured posture (the solved FingerPen posture, or the
FreeFinger reference configuration with the other fingers open), a
one-synergy simplification that is softlab's, not the thesis's.
"""

from __future__ import annotations

import numpy as np

from softlab.errors import SoftlabError


class SimHumanHand:
    """Meets ``softlab.hardware.interfaces.Hand``; adds kinematic queries of the model."""

    # beyond the Hand interface: read-only kinematic queries (the limit guard refuses undeclared methods)
    QUERIES = ("joint_angles", "fingertips", "writing_plane_ellipse")

    def __init__(self, posture: str = "fingerpen", scale: float = 1.0, plane_tilt: float = 0.0):
        from softlab_plugins.hands.human_hand import posture as pst

        self.posture = posture
        self.scale = float(scale)
        self.plane_tilt = float(plane_tilt)
        target = np.zeros(20)
        if posture == "fingerpen":
            q12 = pst.fingerpen_posture(self.scale, self.plane_tilt).q
            target[0:12] = q12  # thumb, index, middle occupy the first 12 joints in both orders
        elif posture == "freefinger":
            target[4:8] = pst.FREEFINGER_Q
        else:
            raise SoftlabError(f"unknown posture '{posture}'", hint="use fingerpen or freefinger")
        self._target = target
        self._closure = 0.0
        self._closed = False

    # -- Hand protocol ------------------------------------------------------------------------------
    def set_closure(self, closure) -> None:
        try:
            arr = np.asarray(closure, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            arr = np.array([np.nan])
        c = float(arr[0]) if arr.size else float("nan")
        if not np.isfinite(c):
            raise SoftlabError(f"closure must be a finite number in [0, 1], got {closure!r}")
        self._closure = min(max(c, 0.0), 1.0)

    def closure(self) -> float:
        return self._closure

    def safe_state(self) -> None:
        """Nothing to de-energise in a model: the hand keeps its posture."""

    def close(self) -> None:
        self._closed = True

    # -- model queries ------------------------------------------------------------------------------
    def joint_angles(self) -> np.ndarray:
        """The 20 joint angles (rad): thumb, index, middle, ring, little × (abd, MCP, PIP, DIP)."""
        return self._closure * self._target

    def fingertips(self) -> dict[str, np.ndarray]:
        """Fingertip positions (m, hand frame)."""
        from softlab_plugins.hands.human_hand.kinematics import hand_fingertips

        return hand_fingertips(self.joint_angles(), self.scale)

    def writing_plane_ellipse(self, kind: str = "section") -> dict:
        """The configured posture's writing-plane velocity ellipse (see ``manipulability.writing_plane_ellipse``)."""
        from softlab_plugins.hands.human_hand.manipulability import writing_plane_ellipse

        return writing_plane_ellipse(self.posture, kind, self.scale, self.plane_tilt)

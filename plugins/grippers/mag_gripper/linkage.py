"""The Mag-Gripper's geometry and configurations (thesis §3.2.1-3.2.2): actuator stroke, jaw opening, conf(ae, sr, at).

One degree of actuation: the PQ12 actuator's stroke both pushes the
electromagnet out and opens the jaws through the linkage. Extended, the jaws
are open 13 cm and the magnet is the most prominent part (pre-grasping);
retracted, the jaws are closed and their tips are the most prominent. The
thesis gives no link lengths, so the jaw opening is taken linear in the
stroke between the firmware's two end targets; the structure's outer width
closed is 9 cm (a constant of the body, not of the stroke).

Positions are in the potentiometer's ADC counts (the firmware's unit);
``opening_from_counts`` / ``counts_for_opening`` convert to metres.
"""

from __future__ import annotations

STROKE = 0.020            # m, PQ12 stroke
POT_LO, POT_HI = 30, 990  # counts at the end stops (the harness's potentiometer)
POT_CLOSED, POT_OPEN = 60, 960  # the firmware's targets: jaws closed / fully open
POT_HALF = (POT_CLOSED + POT_OPEN) // 2
OPEN_WIDTH = 0.13         # m, maximum jaw opening
CLOSED_WIDTH = 0.09       # m, outer width of the closed structure
HALF_OPENING = OPEN_WIDTH / 2  # the release configuration

# configurations: the firmware's state names and the thesis's
CONFIGURATIONS = {"IDLE": "idle", "PRE": "pre_grasping", "GRASP": "grasping", "REL": "release", "FAULT": "fault"}


def opening_from_counts(pos: float) -> float:
    """Jaw opening (m) at a potentiometer reading (counts), clamped to [0, OPEN_WIDTH]."""
    f = (float(pos) - POT_CLOSED) / (POT_OPEN - POT_CLOSED)
    return OPEN_WIDTH * min(1.0, max(0.0, f))


def counts_for_opening(width: float) -> int:
    """The potentiometer target (counts) for a jaw opening (m); ValueError outside [0, OPEN_WIDTH]."""
    w = float(width)
    if not 0.0 <= w <= OPEN_WIDTH:  # NaN fails both comparisons
        raise ValueError(f"jaw opening {w!r} m outside [0, {OPEN_WIDTH}] m")
    return int(round(POT_CLOSED + (POT_OPEN - POT_CLOSED) * w / OPEN_WIDTH))


def magnet_extension(pos: float) -> float:
    """How far the electromagnet is pushed out (m) at a potentiometer reading: the actuator's stroke."""
    return STROKE * min(1.0, max(0.0, (float(pos) - POT_LO) / (POT_HI - POT_LO)))


def conf(ae: bool, sr: bool, at: str) -> str:
    """conf(ae, sr, at) of §3.2.2: electromagnet active, sensor read, actuator translating ("open"/"close"/"half"/"hold").

    pre-grasping: magnet on, FSR read, jaws (going) open; grasping: magnet
    off, jaws closing/closed on the contact; release: magnet off, readings
    discarded, jaws to half opening. Anything else is idle.
    """
    if sr and at == "open":
        return "pre_grasping"
    if not ae and not sr and at == "close":
        return "grasping"
    if not ae and not sr and at == "half":
        return "release"
    return "idle"

"""The outcome of a tabletop grasp: success (``held_during_lift``) and one label of §1.4.1's failure modes.

What a trial observed is gathered in :class:`Evidence` (by the method, from
the physics in simulation); :func:`judge` turns it into ``(success, label,
reason)`` by fixed rules, the same for every hand, object and alignment.
Nothing here is tuned to a thesis number: the tolerances are options with
the values stated in docs/ch1_tabletop.md, chosen before any run.

Success, ``held_during_lift`` (§1.3.2: "the hand could stably hold the
object while the arm was lifting for 6 seconds"): at the end of the lift the
object is off the table (its lowest point ``clear_m`` above the top, no
object-table contact) and, from the moment it left the table to the end of
the lift, its position in the wrist frame moved less than
``hold_tolerance_m`` (before it leaves, a soft hand's fingers stretch while
the object still rests on the table: that is not slip).

Failure labels, the first rule that applies wins:

==========================  ===========================================================
``no_grasp_found``          the planner found no grasp on the depth image
``unreachable``             the arm cannot reach the pre-grasp, grasp or lift pose
``hand_cannot_close``       after the close command the hand's measured closure stayed
                            below ``closed_fraction`` of the command
``too_heavy``               the object was lifted off the table, then slid out of the
                            hand (moved more than the tolerance relative to the wrist),
                            whatever became of it afterwards
``knocked_off_table``       the object left the table's surface (fell off its edge)
                            without having been lifted
``wrist_collision``         the wrist (not the fingers) touched the object on the way
                            down (the hollow box's failure, §1.4.1)
``stuck_on_higher_part``    the force threshold was crossed with the closure's centre
                            still ``stuck_m`` above the planned grasp centre (the
                            bowling pin's neck, §1.4.1)
``pushed_aside``            the object moved ``pushed_m`` on the table before the hand
                            closed (rolled or pushed by the descending hand)
``not_caged``               none of these: the hand closed about the planned centre
                            and did not cage the object (the big funnel's failure)
==========================  ===========================================================
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

LABELS = ("success", "pushed_aside", "wrist_collision", "stuck_on_higher_part", "too_heavy", "not_caged",
          "no_grasp_found", "unreachable", "hand_cannot_close", "knocked_off_table")
FAILURES = LABELS[1:]


@dataclass
class Evidence:
    """What one trial observed (lengths in m). None: not observed (the trial ended before, or a real rig)."""

    planned: bool = True
    unreachable: str | None = None  # the arm's reason
    closed_fraction: float | None = None  # measured closure / commanded closure after the close phase
    trigger_above_center_m: float | None = None  # o_h above the planned centre when the force crossed
    pushed_m: float | None = None  # horizontal displacement of the object from capture to closing
    wrist_collision: bool = False
    fell_off: bool = False
    lifted_m: float | None = None  # the object's lowest point above the table, highest during the lift
    final_clearance_m: float | None = None  # ... at the end of the lift
    object_table_contact_end: bool | None = None
    slip_m: float | None = None  # largest displacement of the object in the wrist frame once off the table

    def to_dict(self) -> dict:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(self).items()}


@dataclass(frozen=True)
class Tolerances:
    """The judge's thresholds (m, or a fraction); the method's options give them."""

    hold_tolerance_m: float = 0.02
    clear_m: float = 0.01
    closed_fraction: float = 0.8
    stuck_m: float = 0.02
    pushed_m: float = 0.02


def held(e: Evidence, tol: Tolerances) -> bool:
    """The success criterion ``held_during_lift`` (see the module docstring)."""
    if e.final_clearance_m is None or e.slip_m is None:
        return False
    return (e.final_clearance_m > tol.clear_m and not e.object_table_contact_end
            and e.slip_m < tol.hold_tolerance_m and not e.fell_off)


def judge(e: Evidence, tol: Tolerances) -> tuple[bool, str, str]:
    """(success, label, reason) of a trial's evidence, by the rules of the module docstring."""
    if not e.planned:
        return False, "no_grasp_found", "the planner found no grasp on the depth image"
    if e.unreachable:
        return False, "unreachable", e.unreachable
    if held(e, tol):
        return True, "success", (f"held: {e.final_clearance_m * 1e3:.0f} mm above the table after the lift, "
                                 f"{e.slip_m * 1e3:.1f} mm of slip in the hand")
    if e.closed_fraction is not None and e.closed_fraction < tol.closed_fraction:
        return False, "hand_cannot_close", (f"the hand reached {e.closed_fraction:.0%} of the commanded closure "
                                            f"(below {tol.closed_fraction:.0%})")
    if e.lifted_m is not None and e.lifted_m > tol.clear_m:
        slip = f"{e.slip_m * 1e3:.0f} mm" if e.slip_m is not None else "out"
        return False, "too_heavy", (f"lifted {e.lifted_m * 1e3:.0f} mm off the table, then slid {slip} "
                                    "in the hand" + (" and fell off the table" if e.fell_off else ""))
    if e.fell_off:
        return False, "knocked_off_table", "the object fell off the table before it was lifted"
    if e.wrist_collision:
        return False, "wrist_collision", "the wrist touched the object on the way down"
    if e.trigger_above_center_m is not None and e.trigger_above_center_m > tol.stuck_m:
        return False, "stuck_on_higher_part", (f"the force threshold was crossed "
                                               f"{e.trigger_above_center_m * 1e3:.0f} mm above the grasp centre")
    if e.pushed_m is not None and e.pushed_m > tol.pushed_m:
        return False, "pushed_aside", f"the object moved {e.pushed_m * 1e3:.0f} mm on the table before the closure"
    return False, "not_caged", "the hand closed about the planned centre without caging the object"

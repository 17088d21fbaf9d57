"""Per-hand libraries of closures with their CS, and the choice of a closure for an object (§1.2.2).

Two selection rules:

- ``"thesis"``: the rule the thesis applied in its experiments — a heavy wrap
  for hand-sized objects, a lateral pinch or precision grasp for small ones.
  "Small" is an object whose largest dimension is below
  ``small_object_size`` (default 70 mm: Table 1.1's objects used with heavy
  wraps are all ≥ 90 mm, those used with pinches ≤ 55 mm).
- ``"size"``: the comparison §1.2.2 proposes but leaves undefined. softlab
  defines the **CS size** of a closure as its *aperture*: the extent of the
  reference points' initial positions along ``v_cs``,
  ``max_j r_j,in·v_cs − min_j r_j,in·v_cs`` — the width of the widest object
  the closure's grasping line can straddle, as a parallel-jaw gripper's
  opening. Among closures whose aperture is at least the object's width along
  the grasp direction, the one with the smallest aperture (the closest) is
  chosen; when none is wide enough, the widest, with a warning.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from softlab.lazyimport import module
from softlab.errors import SoftlabError, did_you_mean

from .model import ClosureSignature

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

#: Table 1.1 of the thesis: object -> (dimensions in m, mass in kg). Cylinders as (d, d, h).
OBJECTS: dict[str, tuple[tuple[float, ...], float]] = {
    "chips_can": ((0.075, 0.075, 0.250), 0.205),
    "cuboid_box": ((0.200, 0.100, 0.040), 0.051),
    "sugar_box": ((0.175, 0.089, 0.038), 0.514),
    "pudding_box": ((0.110, 0.089, 0.035), 0.187),
    "funnel": ((0.140, 0.140, 0.140), 0.045),
    "bowling_pin": ((0.170,), 0.017),
    "big_funnel": ((0.150, 0.150, 0.070), 0.096),
    "plastic_bowl": ((0.200, 0.200, 0.075), 0.084),
    "hollow_box": ((0.220, 0.165, 0.045), 0.052),
    "plastic_toy": ((0.090,), 0.066),
    "teddy_bear": ((0.170,), 0.111),
    "small_cube": ((0.025, 0.025, 0.025), 0.008),
    "lego_duplo": ((0.042, 0.030, 0.030), 0.013),
    "strawberry": ((0.055, 0.0438), 0.018),
    "small_vial": ((0.020, 0.020, 0.050), 0.015),
}

SMALL_OBJECT_SIZE = 0.070  # m


def cs_size(r_in: np.ndarray, v_cs: np.ndarray) -> float:
    """CS size (softlab's definition): extent of the initial points along v_cs (m)."""
    s = np.asarray(r_in, float) @ (np.asarray(v_cs, float) / np.linalg.norm(v_cs))
    return float(s.max() - s.min())


@dataclass(frozen=True)
class Closure:
    """One closure of one hand, with its CS (in the hand's wrist frame) and sizes (m)."""

    hand: str
    name: str
    kind: str  # "power", "pinch" or "precision"
    v_cs: np.ndarray
    o_h: np.ndarray
    aperture: float  # CS size: extent of the initial points along v_cs
    closed_width: float  # extent of the final points along v_cs
    reference_points: tuple[str, ...] = ()
    source: str = "computed"  # "computed" (from trajectories) or "thesis"
    extra: dict = field(default_factory=dict)

    @classmethod
    def from_trajectories(cls, hand: str, name: str, kind: str, cs: ClosureSignature, traj: np.ndarray) -> "Closure":
        first, last = cs.window
        return cls(
            hand, name, kind, cs.v_cs, cs.o_h,
            cs_size(traj[first], cs.v_cs), cs_size(traj[last], cs.v_cs), cs.points,
        )

    def to_dict(self) -> dict:
        return {
            "hand": self.hand, "name": self.name, "kind": self.kind,
            "v_cs": [float(x) for x in self.v_cs], "o_h_m": [float(x) for x in self.o_h],
            "aperture_m": self.aperture, "closed_width_m": self.closed_width,
            "reference_points": list(self.reference_points), "source": self.source,
        }


def build_library(hand: str, side: str | None = None) -> list[Closure]:
    """The closures of a hand model with their CS and sizes, from simulated free-space closures."""
    from .simulate import closures, simulate_closure

    out = []
    for name, spec in closures(hand).items():
        r = simulate_closure(hand, name, side)
        out.append(Closure.from_trajectories(hand, name, spec["kind"], r.cs, r.trajectories))
    return out


def object_size(name: str) -> float:
    """Largest dimension (m) of an object of Table 1.1 (names as in :data:`OBJECTS`)."""
    try:
        return max(OBJECTS[name][0])
    except KeyError:
        raise SoftlabError(f"unknown object '{name}'", hint=did_you_mean(name, OBJECTS)) from None


def select_closure(
    closures: list[Closure],
    size: float,
    rule: str = "size",
    small_object_size: float = SMALL_OBJECT_SIZE,
) -> tuple[Closure, list[str]]:
    """The closure for an object of ``size`` (m): its width along the grasp direction for
    ``rule="size"``, its largest dimension for ``rule="thesis"``. Returns (closure, warnings)."""
    if not closures:
        raise SoftlabError("the hand has no closures to choose from")
    if not size > 0:
        raise SoftlabError(f"object size must be positive, got {size}")
    warnings: list[str] = []
    if rule == "thesis":
        wanted = ("power",) if size >= small_object_size else ("precision", "pinch")
        for kind in wanted:
            match = [c for c in closures if c.kind == kind]
            if match:
                return match[0], warnings
        warnings.append(f"no {' or '.join(wanted)} closure for this hand: using '{closures[0].name}'")
        return closures[0], warnings
    if rule == "size":
        wide = [c for c in closures if c.aperture >= size]
        if wide:
            return min(wide, key=lambda c: c.aperture), warnings
        best = max(closures, key=lambda c: c.aperture)
        warnings.append(
            f"no closure opens to {size * 1000:.0f} mm; the widest ('{best.name}', {best.aperture * 1000:.0f} mm) is used"
        )
        return best, warnings
    raise SoftlabError(f"unknown selection rule '{rule}'", hint=did_you_mean(rule, ["size", "thesis"]))

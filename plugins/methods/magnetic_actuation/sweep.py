"""The ``magnetic_design_sweep`` method: the probability that guidance succeeds, per magnet design (§2.2.1).

A cheap model, not MuJoCo: the fingertip is a point mass in the damped
dynamics of Eq. 2.2, ``M a = F - beta v``, where F is the target magnet's
dipole force (Eq. 2.4) plus the finger's elastic return towards where it
rests (a spring, ``softlab_plugins.magnetics.physics.integrate_dynamics``).
The spring, mass and damping come from the RBO Hand 2 model's own numbers
(:func:`fingertip_model`): the tip's compliance along the closing path is
``sum d_i² / k_i`` over the hinges (d_i: hinge to tip), sideways
``lateral_ratio`` times stiffer, along the finger 10 times stiffer; the
effective mass is a quarter of the finger's (a cantilever's tip-equivalent
mass); the damping gives the bending mode a damping ratio of 0.3.

One trial is one design (levels ``current`` A, ``turns``, ``grade``,
``magnet`` "DxH" mm, ``displacement_mm`` = |r|). It draws ``samples``
displacements (Monte-Carlo, from the trial's seeded generator): the nominal
direction [25, 10, 4] scaled to |r|, plus Gaussian error of ``spread_mm``
per axis, in the fingertip frame (x closing path, y sideways, z out of the
tip). Success of a sample: the magnets touch (centres 14 mm apart: the tip's
9 mm capsule, the target's 5 mm) within ``duration_s``. Metrics:
``p_success``, ``moment_em``, ``moment_pm``, ``force_start_mN`` (at the
nominal displacement), ``samples``; the trial counts as a success when ``p_success`` is at least 0.5.
``softlab magnet chart RUN`` plots them.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from softlab.api import Method, TrialResult

#: remanence B_r (T) of sintered NdFeB grades: datasheet minimums; "N52_thesis" is the thesis's 1 T
GRADES = {"N35": 1.17, "N42": 1.28, "N48": 1.37, "N52": 1.42, "N52_thesis": 1.0}
NOMINAL_DIRECTION = (25.0, 10.0, 4.0)
CONTACT = 0.014  # m: tip capsule (9 mm) + target sphere (5 mm)


def parse_magnet(text: str) -> tuple[float, float]:
    """'10x5' -> (0.010, 0.005) m: a cylinder's diameter and height in mm."""
    from softlab.errors import SoftlabError

    try:
        d, h = (float(x) for x in str(text).lower().split("x"))
    except ValueError:
        raise SoftlabError(f"magnet size {text!r}: expected DIAMETERxHEIGHT in mm, e.g. 10x5") from None
    if not (0 < d <= 100 and 0 < h <= 100 and math.isfinite(d) and math.isfinite(h)):
        raise SoftlabError(f"magnet size {text!r}: diameter and height must be in (0, 100] mm")
    return d * 1e-3, h * 1e-3


def fingertip_model(finger: str = "index", lateral_ratio: float = 4.0) -> dict:
    """Stiffness (N/m, diagonal in the fingertip frame), mass (kg) and damping (N·s/m) of the cheap model."""
    from softlab_plugins.hands.rbo_hand2 import model as hand

    length = hand.FINGERS[finger][1]
    seg = length / hand.SEGMENTS
    compliance = sum(((hand.SEGMENTS - i) * seg) ** 2 / (hand.K_FINGER * hand.GRADING[i])
                     for i in range(hand.SEGMENTS))
    k = 1.0 / compliance
    r = hand.RADIUS
    mass = 1100.0 * (math.pi * r * r * length + 4.0 / 3.0 * math.pi * r ** 3) / 4.0
    return {"stiffness": (k, lateral_ratio * k, 10.0 * k), "mass": mass, "damping": 2 * 0.3 * math.sqrt(k * mass)}


class DesignSweepOptions(BaseModel):
    """Options of the design sweep (the levels of the same names override them per trial)."""

    model_config = ConfigDict(extra="forbid")
    current: float = Field(0.41, ge=-20, le=20, description="A, electromagnet current")
    turns: float = Field(1200, gt=0, le=1e5, description="windings N")
    coil_area_mm2: float = Field(133.0, gt=0, le=1e4, description="mm², coil cross-section S")
    grade: str = Field("N52_thesis", description="permanent magnet grade: " + ", ".join(GRADES))
    magnet: str = Field("10x5", description="cylinder DIAMETERxHEIGHT, mm")
    displacement_mm: float = Field(27.2, gt=CONTACT * 1e3, le=200, description="mm, |r| of the displacement")
    spread_mm: float = Field(3.0, ge=0, le=50, description="mm, Monte-Carlo error per axis")
    samples: int = Field(64, ge=1, le=100000, description="Monte-Carlo draws per design")
    lateral_ratio: float = Field(4.0, gt=0, le=1000, description="sideways/bending stiffness of the finger")
    duration_s: float = Field(1.0, gt=0, le=60, description="s, simulated")
    dt: float = Field(1e-3, gt=0, le=0.01, description="s, integration step")


class DesignSweep(Method):
    """P(guidance succeeds) per electromagnet/magnet design, Monte-Carlo over the displacement (Eq. 2.2)."""

    name = "magnetic_design_sweep"
    summary = "Design chart of magnetic guidance: P(success) over current, turns, grade, size, displacement"
    roles: dict = {}
    Options = DesignSweepOptions

    @classmethod
    def metric_names(cls, options):
        return ("p_success", "moment_em", "moment_pm", "force_start_mN", "samples")

    def run_trial(self, ctx: Any) -> TrialResult:
        from softlab.errors import SoftlabError

        levels = {k: v for k, v in ctx.trial.levels.items() if k in DesignSweepOptions.model_fields}
        try:
            o = DesignSweepOptions(**{**self.options.model_dump(), **levels})
        except Exception as exc:
            raise SoftlabError(f"trial {ctx.trial.index}: levels {levels} are not valid options: {exc}") from None
        ctx.checkpoint()
        out = guidance_probability(o, ctx.rng)
        ctx.record("design", {k: [v] for k, v in out.items()}, t=[ctx.clock.now()])
        return TrialResult(success=out["p_success"] >= 0.5, outcome=f"P = {out['p_success']:.2f}", metrics=out)


def guidance_probability(o: DesignSweepOptions, rng) -> dict:
    """Monte-Carlo estimate of P(success) for one design (module docstring); pure but for ``rng``."""
    import numpy as np

    from softlab.errors import SoftlabError
    from softlab_plugins.magnetics.physics import (cylinder_moment, dipole_force, electromagnet_moment,
                                                   integrate_dynamics)

    if o.grade not in GRADES:
        from softlab.errors import did_you_mean

        raise SoftlabError(f"unknown magnet grade {o.grade!r}", hint=did_you_mean(o.grade, list(GRADES)))
    d, h = parse_magnet(o.magnet)
    em = float(electromagnet_moment(o.turns, o.current, o.coil_area_mm2 * 1e-6))
    pm = float(cylinder_moment(GRADES[o.grade], d, h))
    tip = fingertip_model("index", o.lateral_ratio)
    k = np.asarray(tip["stiffness"])
    nominal = np.asarray(NOMINAL_DIRECTION) / np.linalg.norm(NOMINAL_DIRECTION) * o.displacement_mm * 1e-3
    r = nominal + rng.normal(0.0, o.spread_mm * 1e-3, size=(o.samples, 3))
    # keep samples that start outside contact (a draw inside it is a touch already: counted a success)
    inside = np.linalg.norm(r, axis=1) <= CONTACT * 1.001
    r_out = r[~inside]
    x = np.array([1.0, 0.0, 0.0])  # both moments along the closing path: coaxial, attracting
    hits = int(inside.sum())
    if len(r_out) and em != 0:
        p0 = -r_out  # the tip relative to the target (the fixed magnet at the origin)

        def spring(p, v):
            return -k * (p - p0)

        steps = int(round(o.duration_s / o.dt))
        tr = integrate_dynamics(p0, np.zeros(3), em * x, pm * x, tip["mass"], tip["damping"], o.dt, steps,
                                contact=CONTACT, extra_force=spring)
        hits += int((tr.contact_step >= 0).sum())
    f0 = dipole_force(pm * x, em * x, -nominal) if em != 0 else np.zeros(3)
    return {"p_success": hits / o.samples, "moment_em": em, "moment_pm": pm,
            "force_start_mN": float(np.linalg.norm(f0) * 1e3), "samples": float(o.samples)}

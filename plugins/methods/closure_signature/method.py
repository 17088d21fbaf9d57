"""The ``closure_signature`` method: per trial, close the hand in free space, track its points, compute the CS.

A trial: reset the world, drive the hand to the closure's starting input and
let it settle (the pre-shape, not recorded, §1.1.2), command the closing
input, and record the reference points at ``rate_hz`` until the points are
still or ``timeout_s`` passes; then fit the CS (:mod:`.model`). The closure
comes from the trial's level of the variable ``closure`` (or the option).
Points come from the hand model's sites (``sim``); a real hand needs a
motion-capture PointSource in the role ``mocap`` whose samples carry
``point, x, y, z`` (m).

Metrics: ``v_cs_x/y/z``, ``o_h_x/y/z_mm``, ``lambda_min``, ``residual_mm``,
and where the thesis reports a CS for this hand and closure,
``thesis_angle_deg`` and ``thesis_o_h_distance_mm``. The stream ``points``
holds t (s) and ``<point>_x/_y/_z`` (m, wrist frame).
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from softlab.api import Method, TrialResult


class ClosureSignatureMethod(Method):
    """Close a hand in free space, track its reference points and compute the Closure Signature."""

    name = "closure_signature"
    summary = "Close a hand in free space, track its reference points, compute the CS (thesis §1.1)"
    roles = {"hand": "Hand"}

    @classmethod
    def metric_names(cls, options):
        return ("v_cs_x", "v_cs_y", "v_cs_z", "o_h_x_mm", "o_h_y_mm", "o_h_z_mm", "lambda_min", "residual_mm",
                "frames", "thesis_angle_deg", "thesis_o_h_distance_mm")

    class Options(BaseModel):
        """Options of the closure-signature trial."""

        model_config = ConfigDict(extra="forbid")
        hand: str = Field("pisa_iit_softhand", description="hand model whose closures are used (pisa_iit_softhand, rbo_hand2)")
        closure: str = Field("heavy_wrap", description="closure when the protocol has no 'closure' variable")
        rate_hz: float = Field(100.0, gt=0, le=1000, description="Hz, tracking and control rate")
        ramp_s: float = Field(1.0, ge=0, description="s, ramp of a single closure input")
        settle_speed: float = Field(0.002, gt=0, description="m/s, the points count as still below this speed")
        timeout_s: float = Field(5.0, gt=0, description="s, longest closing phase")

    def run_trial(self, ctx: Any) -> TrialResult:
        import numpy as np

        from .model import closure_signature
        from .simulate import closures, compare_with_thesis

        o = self.options
        closure = str(ctx.trial.levels.get("closure", o.closure))
        spec = closures(o.hand)[closure]
        hand = ctx.devices["hand"]
        points = list(spec["points"])
        if not callable(getattr(hand, "reference_points", None)):
            return TrialResult(success=None, outcome="untracked",
                               notes="this hand reports no reference points: add a motion-capture device (role mocap)")
        if callable(getattr(hand, "reset", None)):
            hand.reset()
        n_act = len(getattr(hand, "actuators", [0]))
        active = spec.get("actuators")

        def inputs(value: float):
            if active is None or n_act == 1:
                return value
            names = hand.actuators
            return np.array([value if a in active else 0.0 for a in names])

        dt = 1.0 / o.rate_hz
        ctx.state("pre-shape")
        hand.set_closure(inputs(float(spec["from"])))
        last = {"p": None}

        def settle(tick):
            p = np.array(list(hand.reference_points(points).values()))
            still = last["p"] is not None and np.max(np.linalg.norm(p - last["p"], axis=1)) / dt < o.settle_speed
            last["p"] = p
            return not (still and tick.index > 5)

        ctx.control_loop(settle, rate_hz=o.rate_hz, max_ticks=int(2.0 * o.rate_hz))
        ctx.checkpoint()
        ctx.state("closing")
        t, frames = [], []
        lo, hi = float(spec["from"]), float(spec["to"])
        t0 = ctx.clock.now()
        last["p"] = None

        def close(tick):
            s = 1.0 if o.ramp_s == 0 or n_act > 1 else min(1.0, (tick.index * dt) / o.ramp_s)
            hand.set_closure(inputs(lo + (hi - lo) * s))
            p = np.array(list(hand.reference_points(points).values()))
            t.append(ctx.clock.now() - t0)
            frames.append(p)
            still = last["p"] is not None and np.max(np.linalg.norm(p - last["p"], axis=1)) / dt < o.settle_speed
            last["p"] = p
            return not (still and tick.index * dt > o.ramp_s + 0.3)

        stats = ctx.control_loop(close, rate_hz=o.rate_hz, max_ticks=int(o.timeout_s * o.rate_hz))
        traj = np.asarray(frames)
        cols = {f"{n}_{a}": traj[:, j, i] for j, n in enumerate(points) for i, a in enumerate("xyz")}
        ctx.record("points", cols, t=np.asarray(t) + t0)
        cs = closure_signature(traj, points=points)
        metrics = {
            "v_cs_x": float(cs.v_cs[0]), "v_cs_y": float(cs.v_cs[1]), "v_cs_z": float(cs.v_cs[2]),
            "o_h_x_mm": float(cs.o_h[0] * 1000), "o_h_y_mm": float(cs.o_h[1] * 1000), "o_h_z_mm": float(cs.o_h[2] * 1000),
            "lambda_min": float(cs.eigenvalues[0]), "residual_mm": float(cs.residual_rms * 1000),
            "frames": float(len(t)),
        }
        side = getattr(hand, "side", None) or "right"
        cmp = compare_with_thesis(o.hand, closure, side, cs)
        if cmp:
            metrics["thesis_angle_deg"] = cmp["angle_deg"]
            metrics["thesis_o_h_distance_mm"] = cmp["o_h_distance_mm"]
        settled = stats.stopped_by == "step"
        hand.safe_state()
        return TrialResult(
            success=bool(settled and np.all(np.isfinite(cs.v_cs))),
            outcome="settled" if settled else "timeout",
            metrics=metrics,
            notes="; ".join(cs.warnings),
            data={"cs": cs.to_dict("mm")},
        )

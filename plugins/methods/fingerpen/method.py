"""The `fingerpen_study` method: one trial is one figure traced, or one word written, in one posture.

Thesis §5.4. A trial presents the stimulus on the rig's touchscreen (role
``screen``), records its touches as the stream ``touch`` (columns t, x, y,
stroke, pointer; CSS px, s) at the screen's rate until the participant is
done, and computes the metrics of ``metrics.trial_metrics``: the word's
bounding box (Exp. 1) or the displaced copy's nearest-neighbour errors
(Exp. 2), and the time from first touch to lift.

Lengths are in mm when the trial's screen records ``mm_per_px`` (the touchscreen's
``screen_width_mm``: required by the real backend, optional for the virtual
phone), else in figure px; give a virtual rig the same screen to compare it
with a real run in mm.

Which stimulus and posture: the trial's levels of ``figure_variable`` and
``posture_variable`` (or the options' ``figure``/``posture`` when the
protocol has no such variable). Virtual participants answer questionnaires
through :meth:`FingerPenStudy.answer_questionnaire`.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from softlab.api import Method, TrialContext, TrialResult
from softlab_plugins.methods.fingerpen.writer import WriterModel


class FingerPenOptions(BaseModel):
    """Options of the FingerPen study method."""

    model_config = ConfigDict(extra="forbid")

    figure_variable: str = Field("figure", description="protocol variable naming the stimulus")
    posture_variable: str = Field("posture", description="protocol variable naming the hand posture")
    figure: str = Field("ciao", description="stimulus when the protocol has no figure variable")
    posture: str = Field("fingerpen", description="posture when the protocol has no posture variable")
    postures: list[str] = Field(["fingerpen", "freefinger"], min_length=2, max_length=2,
                                description="studied posture, then the baseline (questionnaires, tables)")
    displacement_px: list[float] = Field([0.0, 380.0], min_length=2, max_length=2,
                                         description="start circle below the figure's start (CSS px)")
    timeout_s: float = Field(120.0, gt=0, description="a trial with no lift by then is cut off (s)")
    rate_hz: float = Field(10.0, gt=0, description="how often the screen is polled (Hz); the touches keep their own ~50 Hz times")


class FingerPenStudy(Method):
    """Trace figures and write a word on a touchscreen in a given hand posture (thesis §5.4)."""

    name = "fingerpen_study"
    summary = "FingerPen study: trace figures / write CIAO on a touchscreen; box, NN errors, time"
    Options = FingerPenOptions
    #: the protocol's ``participants.model`` is validated against the virtual writer's options
    ParticipantModel = WriterModel
    roles = {"screen": "PointSource"}

    @classmethod
    def metric_names(cls, options):
        return ("time", "width", "height", "mean_err", "max_err", "std_err", "samples")

    def stimulus(self, ctx: TrialContext) -> tuple[str, str]:
        o = self.options
        levels = ctx.trial.levels
        return str(levels.get(o.figure_variable, o.figure)), str(levels.get(o.posture_variable, o.posture))

    def run_trial(self, ctx: TrialContext) -> TrialResult:
        import numpy as np

        from softlab_plugins.methods.fingerpen.figures import figure
        from softlab_plugins.methods.fingerpen.metrics import mm_per_px_of, trial_metrics

        o = self.options
        name, posture = self.stimulus(ctx)
        fig = figure(name)
        screen = ctx.devices["screen"]
        offset = (0.0, 0.0) if fig.kind == "word" else tuple(float(v) for v in o.displacement_px)
        if getattr(screen, "operator_paced", False):
            # a person's screen (the capture page): the operator shows each trial when the participant is set
            ctx.state("ready")
            url = getattr(screen, "url", None)  # where the page is, in the monitor's prompt (the run's own token)
            ctx.ask("show the next task on the participant's screen" + (f" (page: {url})" if url else ""),
                    choices=["show"], default="show")
        ctx.state("present")
        screen.present({"figure": fig.name, "kind": fig.kind, "offset": offset, "posture": posture,
                        "participant": ctx.participant, "seed": ctx.trial.seed, "box": fig.box}, ctx.clock)
        ctx.state("writing")
        cols: dict[str, list] = {k: [] for k in ("t", "x", "y", "stroke", "pointer")}
        extra: list[str] = []  # the page's pressure and contact size, when the backend has them

        def step(tick) -> bool:
            if hasattr(screen, "events"):
                for kind, message in screen.events():
                    ctx.event(kind, message)
            samples = screen.poll()
            if samples:
                if not extra and not cols["t"]:
                    extra.extend(k for k in ("pressure", "width", "height") if k in samples[0])
                chunk = {k: np.array([s[k] for s in samples], float) for k in (*cols, *extra)}
                ctx.record("touch", chunk, t=chunk["t"])
                for k in cols:
                    cols[k].extend(chunk[k].tolist())
            return not screen.done()

        stats = ctx.control_loop(step, rate_hz=o.rate_hz, duration=o.timeout_s)
        touch = {k: np.asarray(v, float) for k, v in cols.items()}
        data = {"figure": fig.name, "posture": posture, "offset": list(offset),
                "screen": dict(getattr(screen, "screen", {}))}
        if touch["t"].size == 0:
            return TrialResult(success=False, outcome="no touches", data=data)
        # a screen of known size (a real one must say it) gives lengths in mm, a virtual one without it figure px
        metrics = trial_metrics(touch, fig.name, offset, mm_per_px_of(data["screen"]))
        finished = screen.done()
        ctx.state("done")
        return TrialResult(
            success=bool(finished),
            outcome=("written" if fig.kind == "word" else "traced") if finished else "timeout",
            metrics=metrics,
            notes="" if finished else f"no final lift within {o.timeout_s:g} s ({stats.ticks} polls)",
            data=data,
        )

    def answer_questionnaire(self, questionnaire: Any, participant: Any) -> dict:
        """A virtual participant's answers (item id -> choice/score), seeded by the participant."""
        import numpy as np

        from softlab_plugins.methods.fingerpen.questionnaire import virtual_answers

        items = questionnaire["items"] if isinstance(questionnaire, dict) else questionnaire.items
        qname = questionnaire["name"] if isinstance(questionnaire, dict) else questionnaire.name
        tag = sum(ord(c) * 31**i for i, c in enumerate(str(qname))) % (2**31)
        rng = np.random.default_rng([int(getattr(participant, "seed", 0) or 0), 0x0A55, tag])
        return virtual_answers(items, participant, tuple(self.options.postures), rng)

    def summarize(self, trials: Any, protocol: Any) -> dict:
        """The thesis's tables: paired FP−FF comparisons per phase/figure/metric, the workspace share."""
        from softlab_plugins.methods.fingerpen.tables import (
            TRACE_METRICS, WORD_METRICS, descriptives, posture_comparisons, workspace_reduction,
        )

        # `softlab show` calls this on an instance made without __init__: read the options from the protocol
        o = getattr(self, "options", None)
        if not isinstance(o, FingerPenOptions):
            raw = getattr(getattr(protocol, "method", None), "options", None) or {}
            o = FingerPenOptions.model_validate(raw)
        out: dict[str, Any] = {}
        comps = posture_comparisons(trials, posture_var=o.posture_variable, postures=o.postures,
                                    figure_var=o.figure_variable)
        if comps:
            out["posture comparison (FingerPen − FreeFinger, paired)"] = comps
        ws = workspace_reduction(trials, posture_var=o.posture_variable, postures=o.postures)
        if ws:
            out["workspace reduction (Fig. 5.4c)"] = [ws]
        desc = descriptives(trials, by=["phase", f"level.{o.figure_variable}", f"level.{o.posture_variable}"],
                            metrics=list(dict.fromkeys(WORD_METRICS + TRACE_METRICS)))
        if desc:
            out["descriptives (per-participant means)"] = desc
        return out

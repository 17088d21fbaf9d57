"""Built-in success criteria (operator, result, threshold) and the duration metric.

- ``operator``: the operator's verdict decides (the engine asks for it after
  each trial; headless runs leave success undecided). Its ``evaluate``
  returns None: it is a marker the engine recognises.
- ``result``: the method's own ``TrialResult.success``.
- ``threshold``: a metric compared with a bound, e.g. ``{metric: error, op:
  "<=", value: 0.01}``. A missing or NaN metric is a failure.
- metric ``duration``: the attempt's length on the run's clock (s), or the
  time span of a named stream's samples.
"""

from __future__ import annotations

import math
import operator as _op
from typing import Any, Literal, Optional

from pydantic import BaseModel, ConfigDict, Field

from softlab.api import Criterion, Metric
from softlab.hookspecs import hookimpl

OPS = {"<": _op.lt, "<=": _op.le, ">": _op.gt, ">=": _op.ge, "==": _op.eq, "!=": _op.ne}


class OperatorCriterion(Criterion):
    """Success is the operator's verdict, given after each trial."""

    name = "operator"
    summary = "success is the operator's verdict, asked after each trial (headless: undecided)"

    def evaluate(self, result, streams, trial):
        return None


class ResultCriterion(Criterion):
    """Success is what the method itself reported."""

    name = "result"
    summary = "success is the method's own TrialResult.success"

    def evaluate(self, result, streams, trial):
        return result.success


class ThresholdCriterion(Criterion):
    """Success when a metric compares with a bound (e.g. error <= 0.01)."""

    name = "threshold"
    summary = "success when a metric compares with a bound (metric, op, value)"

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")
        metric: str = Field(description="name of the metric (the method's or a metric plugin's)")
        op: Literal["<", "<=", ">", ">=", "==", "!="] = Field("<=", description="comparison")
        value: float = Field(description="the bound, in the metric's unit", allow_inf_nan=False)

    @classmethod
    def metrics_used(cls, options):
        return (options.metric,)

    def evaluate(self, result, streams, trial):
        v = (result.metrics or {}).get(self.options.metric)
        if v is None:
            return False
        try:
            v = float(v)
        except (TypeError, ValueError):
            return False
        if math.isnan(v):
            return False
        return bool(OPS[self.options.op](v, self.options.value))


class DurationMetric(Metric):
    """The attempt's duration (s) on the run's clock, or the span of one stream's samples."""

    name = "duration"
    summary = "trial duration in s (run clock), or the time span of a named stream"

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")
        stream: Optional[str] = Field(None, description="time span of this stream's samples instead")
        name: str = Field("duration", description="name of the metric column")

    @classmethod
    def metric_names(cls, options):
        return (options.name,)

    def evaluate(self, result, streams, trial) -> dict[str, float]:
        src: Any = streams.get(self.options.stream) if self.options.stream else streams.get("_trial")
        if not src or "t" not in src or len(src["t"]) == 0:
            return {self.options.name: math.nan}
        t = src["t"]
        return {self.options.name: float(t[-1] - t[0])}


@hookimpl
def register_criteria(register):
    register(OperatorCriterion)
    register(ResultCriterion)
    register(ThresholdCriterion)


@hookimpl
def register_metrics(register):
    register(DurationMetric)

"""After a trial: metric and criterion plugins evaluated on the result and the recorded streams.

Criteria and metrics receive ``streams``: stream -> column name -> 1-D
array (always with "t"), plus a synthetic stream ``"_trial"`` whose ``t`` is
``[t_start, t_stop]`` of the attempt on the run's clock, so time-based
metrics (``duration``) need no stream of their own.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from softlab.api import TrialResult, TrialSpec

OPERATOR = "operator"


def build_criterion(loaded: Any, pm: Any):
    """The protocol's criterion instance, or None (the method's own success), or OPERATOR."""
    crit = loaded.protocol.success
    if crit is None:
        return None
    if crit.plugin == OPERATOR:
        return OPERATOR
    cls = pm.get("criterion", crit.plugin).cls
    opts = loaded.criterion_options if loaded.criterion_options is not None else cls.Options(**crit.options)
    return cls(opts)


def build_metrics(loaded: Any, pm: Any) -> list:
    out = []
    opts = list(loaded.metric_options or [])
    for i, ref in enumerate(loaded.protocol.metrics):
        cls = pm.get("metric", ref.plugin).cls
        o = opts[i] if i < len(opts) and opts[i] is not None else cls.Options(**ref.options)
        out.append(cls(o))
    return out


def _number(v: Any) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return math.nan
    return f


def evaluate(result: TrialResult, streams: dict, spec: TrialSpec, criterion: Any, metrics: list,
             errors: list[str]) -> TrialResult:
    """A copy of ``result`` with the metric plugins' values merged in and success decided by the criterion.

    A plugin that raises is reported in ``errors`` and leaves its value out
    (metric) or the success undecided (criterion): a broken plugin must not
    lose a recorded trial.
    """
    merged = {k: _number(v) for k, v in (result.metrics or {}).items()}
    for m in metrics:
        try:
            values = m.evaluate(replace(result, metrics=dict(merged)), streams, spec) or {}
            merged.update({k: _number(v) for k, v in values.items()})
        except Exception as exc:
            errors.append(f"metric {m.name}: {type(exc).__name__}: {exc}")
    out = replace(result, metrics=merged)
    if criterion is None or criterion == OPERATOR:
        return out
    try:
        decided = criterion.evaluate(out, streams, spec)
        out = replace(out, success=None if decided is None else bool(decided))
    except Exception as exc:
        errors.append(f"criterion {criterion.name}: {type(exc).__name__}: {exc}")
        out = replace(out, success=None)
    return out

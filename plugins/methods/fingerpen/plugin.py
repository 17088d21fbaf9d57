"""Plugin module of the FingerPen study: registers the method, the touchscreen sensor and the metrics.

Kept light on purpose (imported whenever the registries load): only the
plugin classes are imported here, and they import numpy/scipy lazily.
"""

from __future__ import annotations

from softlab.hookspecs import hookimpl


@hookimpl
def register_methods(register):
    from softlab_plugins.methods.fingerpen.method import FingerPenStudy

    register(FingerPenStudy)


@hookimpl
def register_sensors(register):
    from softlab_plugins.sensors.touchscreen.plugin import Touchscreen

    register(Touchscreen)


@hookimpl
def register_metrics(register):
    from softlab_plugins.methods.fingerpen.metrics import CompletionTimeMetric, TextBoxMetric, TracingErrorMetric

    register(TextBoxMetric)
    register(TracingErrorMetric)
    register(CompletionTimeMetric)


@hookimpl
def validate_protocol(protocol):
    """Figure levels (and the method's default figure) must name known stimuli."""
    method = getattr(protocol, "method", None)
    if method is None or method.plugin != "fingerpen_study":
        return []
    from softlab.errors import Location, Problem, did_you_mean
    from softlab_plugins.methods.fingerpen.figures import names

    known = names()
    opts = method.options or {}
    var = opts.get("figure_variable", "figure")
    problems = []
    variable = protocol.variables.get(var)
    if variable is not None:
        for i, lv in enumerate(variable.levels):
            if str(lv).lower() not in known:
                problems.append(Problem(f"unknown FingerPen figure '{lv}'",
                                        Location(path=("variables", var, "levels", i)), did_you_mean(str(lv), known)))
    fig = opts.get("figure")
    if fig is not None and str(fig).lower() not in known:
        problems.append(Problem(f"unknown FingerPen figure '{fig}'", Location(path=("method", "options", "figure")),
                                did_you_mean(str(fig), known)))
    return problems


@hookimpl
def report_sections(run):
    if run.method != "fingerpen_study":
        return []
    from softlab_plugins.methods.fingerpen.report import sections

    return sections(run)


@hookimpl
def thesis_results():
    """The thesis's numbers of ch. 5 for ``softlab reproduce thesis`` (the data file beside this module)."""
    from pathlib import Path

    return [Path(__file__).with_name("thesis_ch5.yaml")]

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

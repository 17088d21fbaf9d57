"""Plugin module of the ch. 2 magnetic-actuation methods: registers the methods and the world.

Kept light on purpose (imported whenever the registries load): the classes
import numpy and mujoco lazily.
"""

from __future__ import annotations

from softlab.hookspecs import hookimpl


@hookimpl
def register_methods(register):
    from softlab_plugins.methods.magnetic_actuation.method import MagneticActuation
    from softlab_plugins.methods.magnetic_actuation.sweep import DesignSweep

    register(MagneticActuation)
    register(DesignSweep)


@hookimpl
def register_worlds(register):
    from softlab_plugins.methods.magnetic_actuation.sim import MagneticHandWorld

    register(MagneticHandWorld)


@hookimpl
def validate_protocol(protocol):
    """A variable named like an option of these methods sets that option per trial: each level must be valid."""
    method = getattr(protocol, "method", None)
    if method is None or method.plugin not in ("magnetic_actuation", "magnetic_design_sweep"):
        return []
    from softlab.errors import Location, Problem

    if method.plugin == "magnetic_actuation":
        from softlab_plugins.methods.magnetic_actuation.method import MagneticActuationOptions as Options
    else:
        from softlab_plugins.methods.magnetic_actuation.sweep import DesignSweepOptions as Options
    problems = []
    base = dict(method.options or {})
    for name, variable in protocol.variables.items():
        if name not in Options.model_fields:
            continue
        for i, level in enumerate(variable.levels):
            try:
                o = Options(**{**base, name: level})
                if method.plugin == "magnetic_design_sweep":
                    from softlab_plugins.methods.magnetic_actuation.sweep import GRADES, parse_magnet

                    parse_magnet(o.magnet)
                    if o.grade not in GRADES:
                        raise ValueError(f"unknown grade {o.grade!r} (known: {', '.join(GRADES)})")
            except Exception as exc:
                errors = getattr(exc, "errors", None)
                detail = errors()[0]["msg"] if callable(errors) else str(getattr(exc, "message", None) or exc)
                problems.append(Problem(f"level {level!r} of '{name}' is not a valid {name}: {detail}",
                                        Location(path=("variables", name, "levels", i))))
    return problems


@hookimpl
def thesis_results():
    """The thesis's numbers of ch. 2 for ``softlab reproduce thesis`` (the data file beside this module)."""
    from pathlib import Path

    return [Path(__file__).with_name("thesis_ch2.yaml")]


@hookimpl
def report_sections(run):
    """The design chart of a ``magnetic_design_sweep`` run (the other ch. 2 runs keep the core's tables)."""
    if run.method != "magnetic_design_sweep":
        return []
    from softlab_plugins.methods.magnetic_actuation.report import design_chart_section

    return [design_chart_section(run)]

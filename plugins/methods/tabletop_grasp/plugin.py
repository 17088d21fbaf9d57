"""Plugin module of the ch. 1 tabletop grasp: registers the ``tabletop_grasp`` method and its report section.

Light on purpose (imported whenever the registries load): numpy, mujoco and the planner load with the method.
"""

from __future__ import annotations

from softlab.hookspecs import hookimpl


@hookimpl
def register_methods(register):
    from softlab_plugins.methods.tabletop_grasp.method import TabletopGrasp

    register(TabletopGrasp)


@hookimpl
def report_sections(run):
    if run.method != "tabletop_grasp":
        return []
    from softlab_plugins.methods.tabletop_grasp.report import sections

    return sections(run)


@hookimpl
def validate_protocol(protocol):
    """Each level of a variable named like a per-trial option (object, alignment, closure) must be valid."""
    method = getattr(protocol, "method", None)
    if method is None or method.plugin != "tabletop_grasp":
        return []
    from softlab.errors import Location, Problem
    from softlab_plugins.methods.tabletop_grasp.method import LEVEL_OPTIONS, GraspOptions

    problems = []
    try:
        base = GraspOptions(**{k: v for k, v in (method.options or {}).items() if k not in LEVEL_OPTIONS})
    except Exception:
        return []  # the options' own errors are reported where they are checked
    world = getattr(protocol, "world", None)
    if world is not None and world.plugin == "tabletop":
        for key in ("hand", "side"):
            w = (world.options or {}).get(key)
            if w is not None and w != getattr(base, key):
                problems.append(Problem(f"the method's {key} '{getattr(base, key)}' is not the world's '{w}'",
                                        Location(path=("method", "options", key)),
                                        f"set method.options.{key}: {w} (the world's hand is the one it moves)"))
    for name, variable in protocol.variables.items():
        if name not in LEVEL_OPTIONS:
            continue
        for i, level in enumerate(variable.levels):
            try:
                GraspOptions(**{**base.model_dump(), name: level})
            except Exception as exc:
                errors = getattr(exc, "errors", None)
                detail = errors()[0]["msg"] if callable(errors) else str(exc)
                problems.append(Problem(f"level {level!r} of '{name}' is not a valid {name}: {detail}",
                                        Location(path=("variables", name, "levels", i))))
    return problems

"""Plugin module of cooperative grasping (thesis ch. 4): registers the method, the world, its sim-only devices, the metrics.

Kept light on purpose (imported whenever the registries load): the classes
are imported inside the hooks; they import numpy only, and the controller's
ruckig/filterpy when a trial starts.
"""

from __future__ import annotations

from softlab.hookspecs import hookimpl


@hookimpl
def register_methods(register):
    from softlab_plugins.methods.cooperative_grasp.method import CooperativeTransport

    register(CooperativeTransport)


@hookimpl
def register_worlds(register):
    from softlab_plugins.methods.cooperative_grasp.world import CooperativeTransportWorld

    register(CooperativeTransportWorld)


@hookimpl
def register_sensors(register):
    # what only the transport simulation knows; the arm, the F/T sensor and motion capture are
    # shared devices, registered by softlab_plugins.arms.plugin and softlab_plugins.sensors.plugin
    from softlab_plugins.methods.cooperative_grasp.devices import PatchContact, VirtualOperator

    register(VirtualOperator)
    register(PatchContact)


@hookimpl
def register_metrics(register):
    from softlab_plugins.methods.cooperative_grasp.metrics import CooperativeTransportMetrics

    register(CooperativeTransportMetrics)


@hookimpl
def report_sections(run):
    if run.method != "cooperative_transport":
        return []
    from softlab_plugins.methods.cooperative_grasp.report import sections

    return sections(run)


@hookimpl
def validate_protocol(protocol):
    """Controller levels must be sp/ep, task levels known tasks, and the world's patch the controller's."""
    method = getattr(protocol, "method", None)
    if method is None or method.plugin != "cooperative_transport":
        return []
    from softlab.errors import Location, Problem, did_you_mean
    from softlab_plugins.methods.cooperative_grasp.method import CONTROLLERS, TransportOptions

    problems: list = []
    try:
        opts = TransportOptions(**(method.options or {}))
    except Exception:
        return []  # the Options model reports its own errors with locations
    var = protocol.variables.get(opts.controller_variable)
    if var is not None:
        for i, lv in enumerate(var.levels):
            if str(lv).lower() not in CONTROLLERS:
                problems.append(Problem(
                    f"controller level '{lv}' is neither sp (Single Point) nor ep (Extended Patch)",
                    Location(path=("variables", opts.controller_variable, "levels", i)),
                    did_you_mean(str(lv), CONTROLLERS),
                ))
    var = protocol.variables.get(opts.task_variable)
    if var is not None:
        for i, lv in enumerate(var.levels):
            if str(lv) not in opts.tasks:
                problems.append(Problem(
                    f"task '{lv}' is not defined in method.options.tasks",
                    Location(path=("variables", opts.task_variable, "levels", i)),
                    did_you_mean(str(lv), opts.tasks),
                ))
    world = getattr(protocol, "world", None)
    if world is not None and world.plugin == "cooperative_transport_world":
        patch = ((world.options or {}).get("patch") or {}).get("size", [0.10, 0.10])
        ctrl = tuple(opts.controller.patch)
        if opts.controller.polygon is None and any(abs(float(a) - float(b)) > 1e-9 for a, b in zip(patch, ctrl)):
            problems.append(Problem(
                f"the world's patch is {list(patch)} m but the controller assumes {list(ctrl)} m",
                Location(path=("method", "options", "controller", "patch")),
                "give method.options.controller.patch the world's world.options.patch.size",
            ))
    return problems


@hookimpl
def thesis_results():
    """The thesis's numbers of ch. 4 for ``softlab reproduce thesis`` (the data file beside this module)."""
    from pathlib import Path

    return [Path(__file__).with_name("thesis_ch4.yaml")]

"""Plugin module of the ch. 3 garment grasp: registers the ``mag_gripper_table`` world, the method and ``cloth_view``.

Light on purpose (imported whenever the registries load): mujoco loads with the world.
"""

from __future__ import annotations

from softlab.hookspecs import hookimpl


@hookimpl
def register_worlds(register):
    from softlab_plugins.methods.mag_gripper_grasp.world import MagGripperTableWorld

    register(MagGripperTableWorld)


@hookimpl
def register_sensors(register):
    from softlab_plugins.methods.mag_gripper_grasp.cloth_view import ClothView

    register(ClothView)


@hookimpl
def register_methods(register):
    from softlab_plugins.methods.mag_gripper_grasp.method import MagGripperGrasp

    register(MagGripperGrasp)


@hookimpl
def validate_protocol(protocol):
    """A variable named like an option of the method or the world sets it per trial: each level must be valid."""
    method = getattr(protocol, "method", None)
    if method is None or method.plugin != "mag_gripper_grasp":
        return []
    from softlab.errors import Location, Problem
    from softlab_plugins.methods.mag_gripper_grasp.method import GraspOptions
    from softlab_plugins.methods.mag_gripper_grasp.world import WorldOptions

    problems = []
    for name, variable in protocol.variables.items():
        Options = GraspOptions if name in GraspOptions.model_fields else \
            WorldOptions if name in WorldOptions.model_fields else None
        if Options is None:
            continue
        for i, level in enumerate(variable.levels):
            value = level
            if name in ("magnet", "blind_grasp") and isinstance(level, str):
                word = level.strip().lower()
                value = {"on": True, "true": True, "off": False, "false": False}.get(word, level)
            try:
                Options(**{name: value})
            except Exception as exc:
                errors = getattr(exc, "errors", None)
                detail = errors()[0]["msg"] if callable(errors) else str(exc)
                problems.append(Problem(f"level {level!r} of '{name}' is not a valid {name}: {detail}"
                                        + (" (on or off)" if name in ("magnet", "blind_grasp") else ""),
                                        Location(path=("variables", name, "levels", i))))
    return problems


@hookimpl
def thesis_results():
    """The thesis's numbers of ch. 3 for ``softlab reproduce thesis`` (the data file beside this module)."""
    from pathlib import Path

    return [Path(__file__).with_name("thesis_ch3.yaml")]

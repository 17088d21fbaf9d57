"""Plugin module of the built-in arms: registers the velocity arm (sim, or MoveIt Servo over rosbridge).

Kept light on purpose (imported whenever the registries load): the device
classes are imported inside the hook.
"""

from __future__ import annotations

from softlab.hookspecs import hookimpl


@hookimpl
def register_arms(register):
    from softlab_plugins.arms.velocity_arm import VelocityArm

    register(VelocityArm)

"""Plugin module of the Mag-Gripper (thesis ch. 3): registers the gripper device. Light: classes load in the hook."""

from __future__ import annotations

from softlab.hookspecs import hookimpl


@hookimpl
def register_grippers(register):
    from softlab_plugins.grippers.mag_gripper.device import MagGripper

    register(MagGripper)

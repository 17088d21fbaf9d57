"""Plugin module of the ch. 3 garment grasp: registers the ``mag_gripper_table`` world (and the method).

Light on purpose (imported whenever the registries load): mujoco loads with the world.
"""

from __future__ import annotations

from softlab.hookspecs import hookimpl


@hookimpl
def register_worlds(register):
    from softlab_plugins.methods.mag_gripper_grasp.world import MagGripperTableWorld

    register(MagGripperTableWorld)


@hookimpl
def register_methods(register):
    from softlab_plugins.methods.mag_gripper_grasp.method import MagGripperGrasp

    register(MagGripperGrasp)

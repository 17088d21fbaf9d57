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

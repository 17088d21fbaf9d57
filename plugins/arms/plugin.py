"""Plugin module of the built-in arms: the velocity arm (ch. 4) and the Sawyer and LBR iiwa (ch. 1).

Kept light on purpose (imported whenever the registries load): the device
classes are imported inside the hook.
"""

from __future__ import annotations

from softlab.hookspecs import hookimpl


@hookimpl
def register_arms(register):
    from softlab_plugins.arms.lbr_iiwa import LbrIiwa
    from softlab_plugins.arms.sawyer import Sawyer
    from softlab_plugins.arms.velocity_arm import VelocityArm

    register(VelocityArm)
    register(Sawyer)
    register(LbrIiwa)

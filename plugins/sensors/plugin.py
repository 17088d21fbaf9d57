"""Plugin module of the built-in shared sensors: the ATI Net F/T, motion capture of one body, the depth camera.

Kept light on purpose (imported whenever the registries load): the device
classes are imported inside the hook. The touchscreen is registered by the
fingerpen plugin, which owns it.
"""

from __future__ import annotations

from softlab.hookspecs import hookimpl


@hookimpl
def register_sensors(register):
    from softlab_plugins.sensors.depth_camera import DepthCamera
    from softlab_plugins.sensors.mocap import MocapPose
    from softlab_plugins.sensors.netft import NetFT

    register(NetFT)
    register(MocapPose)
    register(DepthCamera)

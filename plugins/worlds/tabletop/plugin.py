"""Plugin module of the ch. 1 tabletop: registers the ``tabletop`` world.

Light on purpose (imported whenever the registries load): mujoco loads with the world.
"""

from __future__ import annotations

from softlab.hookspecs import hookimpl


@hookimpl
def register_worlds(register):
    from softlab_plugins.worlds.tabletop.world import TabletopWorld

    register(TabletopWorld)

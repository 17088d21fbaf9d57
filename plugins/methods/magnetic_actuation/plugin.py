"""Plugin module of the ch. 2 magnetic-actuation methods: registers the methods and the world.

Kept light on purpose (imported whenever the registries load): the classes
import numpy and mujoco lazily.
"""

from __future__ import annotations

from softlab.hookspecs import hookimpl

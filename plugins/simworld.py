"""What the sim backend of a shared device (``arms/``, ``sensors/``) needs from the world: its ``sim``.

The devices more than one chapter uses reach the simulation through the world's ``sim`` object (the
ch. 4 transport world's and the ch. 3 gripper table's both have one); one check, one message.
"""

from __future__ import annotations

from typing import Any

from softlab.errors import SoftlabError


def need_sim(world: Any, device: str) -> Any:
    """The world's simulation object, or a SoftlabError naming the device and what to add to the protocol."""
    sim = getattr(world, "sim", None)
    if sim is None:
        raise SoftlabError(
            f"the sim backend of '{device}' needs a simulated world (one with a `sim`, such as "
            "cooperative_transport_world)",
            hint="add `world: {plugin: cooperative_transport_world}` (or another simulated world) to the protocol",
        )
    return sim

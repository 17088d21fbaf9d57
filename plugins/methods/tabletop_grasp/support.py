"""What the tabletop grasp needs from the hand models and the scene: closures, rotations, contact heights.

The closures come from the hand models' simulated free-space motions (the closure_signature
plugin's library), computed once per process; the contact height reads a MuJoCo tabletop scene's
contact list (simulation only); the rest are small conversions.
"""

from __future__ import annotations

import functools
import math
from typing import Any

from softlab.errors import SoftlabError, did_you_mean


@functools.lru_cache(maxsize=16)
def simulated_closure(hand: str, name: str, side: str):
    """The hand model's free-space closure (CS, trajectories), computed once per process."""
    from softlab_plugins.methods.closure_signature.simulate import simulate_closure

    return simulate_closure(hand, name, side)


@functools.lru_cache(maxsize=16)
def library_closure(hand: str, name: str, side: str):
    """The :class:`Closure` (CS, aperture) of the library for one hand, closure and side."""
    from softlab_plugins.methods.closure_signature.library import Closure
    from softlab_plugins.methods.closure_signature.simulate import closures

    spec = closures(hand)[name]
    r = simulated_closure(hand, name, side)
    return Closure.from_trajectories(hand, name, spec["kind"], r.cs, r.trajectories)


def choose_closure(o: Any):
    """(closure, its spec, warnings) for the trial: the named one, or 'auto' by the object's size (§1.2.2)."""
    from softlab_plugins.methods.closure_signature.library import object_size, select_closure
    from softlab_plugins.methods.closure_signature.simulate import closures

    specs = closures(o.hand)
    if o.closure == "auto":
        lib = [library_closure(o.hand, n, o.side) for n in specs]
        c, warnings = select_closure(lib, object_size(o.object), rule=o.selection)
        return c, specs[c.name], warnings
    if o.closure not in specs:
        raise SoftlabError(f"{o.hand} has no closure '{o.closure}'", hint=did_you_mean(o.closure, specs))
    return library_closure(o.hand, o.closure, o.side), specs[o.closure], []


def contact_height(sim: Any) -> float | None:
    """Height (m) of the highest contact between the hand and the object in a MuJoCo tabletop scene, or None.

    Reads the scene's contact list (``sim.data``) with its geom classes (``sim.kind``: 1 finger, 2 palm,
    3 wrist, 4 object); a scene without them (another simulator, a script) gives None.
    """
    data, kind = getattr(sim, "data", None), getattr(sim, "kind", None)
    if data is None or kind is None or not hasattr(data, "ncon"):
        return None
    best = None
    for i in range(int(data.ncon)):
        c = data.contact[i]
        k1, k2 = int(kind[c.geom1]), int(kind[c.geom2])
        if {k1, k2} & {1, 2, 3} and 4 in (k1, k2):
            z = float(c.pos[2])
            best = z if best is None else max(best, z)
    return best


def quat_matrix(q) -> Any:
    """Rotation matrix of a unit quaternion w x y z (MuJoCo's order)."""
    import numpy as np

    w, x, y, z = (float(a) for a in np.asarray(q, float) / np.linalg.norm(q))
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _plain(x: Any) -> Any:
    """JSON-able copy of a planner's or aligner's info (arrays to lists, non-finite floats to None)."""
    import numpy as np

    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (str, int, bool)) or x is None:
        return x
    return str(x)

"""The ch. 1 tabletop world (thesis §1.3): a MuJoCo table with one Table 1.1 object, a wrist carrying a soft hand,
the wrist F/T from the contact forces and an overhead depth camera by ray casting.

- :mod:`.objects`: the Table 1.1 catalogue (``OBJECTS``) and how each object is approximated;
- :mod:`.scene`: the scene and :class:`~.scene.TabletopSim`, the simulation the devices share;
- :mod:`.depth`: the ray-cast depth camera and the depth image files (PNG in mm, NPY in m);
- :mod:`.world`: the ``tabletop`` world plugin;
- :mod:`.plugin`: its registration.

The depth-file helpers are importable from the package itself, lazily: every softlab command may import
:mod:`.plugin` (through this package), and numpy must not come with it.
"""

_DEPTH = ("depth_from_rows", "load_depth_npy", "load_depth_png", "save_depth_npy", "save_depth_png")


def __getattr__(name: str):
    if name in _DEPTH:
        from . import depth

        return getattr(depth, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

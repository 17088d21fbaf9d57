"""The ch. 1 tabletop world (thesis §1.3): a MuJoCo table with one Table 1.1 object, a wrist carrying a soft hand,
the wrist F/T from the contact forces and an overhead depth camera by ray casting.

- :mod:`.objects`: the Table 1.1 catalogue (``OBJECTS``) and how each object is approximated;
- :mod:`.scene`: the scene and :class:`~.scene.TabletopSim`, the simulation the devices share;
- :mod:`.depth`: the ray-cast depth camera and the depth image files (PNG in mm, NPY in m);
- :mod:`.world`: the ``tabletop`` world plugin;
- :mod:`.plugin`: its registration.
"""

from .depth import depth_from_rows, load_depth_npy, load_depth_png, save_depth_npy, save_depth_png  # noqa: F401

"""Cooperative human-robot grasping with an extended contact patch (thesis ch. 4).

Science and control live here as import-light modules:

- ``contact``: hard finger, soft finger and Extended Patch contact models (Eqs. 4.3-4.9);
- ``algorithms``: Algorithms 1 (SP) and 2 (EP) and ξ_d = K_c e_c (§4.3);
- ``controller``: ``ControllerOptions`` and the 1 kHz ``ForceController`` step;
- ``cli``: the ``softlab contact`` command group.

The method plugin is ``plugin``; the method ``method`` (options) and
``trial`` (the trial's state machine); the transport world ``world`` and its
operator ``operator``; ``devices`` the sim-only roles (the virtual operator,
the patch's corners). The arm and the F/T sensor that other chapters share are
in ``softlab_plugins.arms`` and ``softlab_plugins.sensors``. Nothing heavy is
imported at package import.
"""

"""Cooperative human-robot grasping with an extended contact patch (thesis ch. 4).

Science and control live here as import-light modules:

- ``contact``: hard finger, soft finger and Extended Patch contact models (Eqs. 4.3-4.9);
- ``algorithms``: Algorithms 1 (SP) and 2 (EP) and ξ_d = K_c e_c (§4.3);
- ``controller``: ``ControllerOptions`` and the 1 kHz ``ForceController`` step;
- ``cli``: the ``softlab contact`` command group.

The method plugin, the transport world and the devices are in ``plugin`` and
``method``. Nothing heavy is imported at package import.
"""

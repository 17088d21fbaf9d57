"""The ``lbr_iiwa`` arm device: KUKA LBR iiwa 14 R820 (thesis ch. 1: the left SoftHand, precision grasps).

Kinematics from ``devices/arms/lbr_iiwa14.yaml`` (:mod:`softlab_plugins.arms.chain`);
the interface and the sim backend are :mod:`softlab_plugins.arms.chain_arm`'s.
"""

from __future__ import annotations

from softlab_plugins.arms.chain_arm import ArmOptions, ChainArmPlugin


class IiwaOptions(ArmOptions):
    """Options of the lbr_iiwa device."""


class LbrIiwa(ChainArmPlugin):
    """KUKA LBR iiwa 14: the wrist on straight Cartesian moves (sim: the world's wrist)."""

    name = "lbr_iiwa"
    arm = "lbr_iiwa14"
    summary = "KUKA LBR iiwa 14 7-DoF arm: straight Cartesian wrist moves with IK checks (sim: the world's wrist)"
    Options = IiwaOptions
    backends = ("sim",)

"""The ``sawyer`` arm device: Rethink Robotics Sawyer (thesis ch. 1: the right SoftHand and the RBO Hand 2).

Kinematics from ``devices/arms/sawyer.yaml`` (:mod:`softlab_plugins.arms.chain`);
the interface and the sim backend are :mod:`softlab_plugins.arms.chain_arm`'s.
"""

from __future__ import annotations

from softlab_plugins.arms.chain_arm import ArmOptions, ChainArmPlugin


class SawyerOptions(ArmOptions):
    """Options of the sawyer device."""


class Sawyer(ChainArmPlugin):
    """Rethink Sawyer: the wrist on straight Cartesian moves (sim: the world's wrist)."""

    name = "sawyer"
    arm = "sawyer"
    summary = "Rethink Sawyer 7-DoF arm: straight Cartesian wrist moves with IK checks (sim: the world's wrist)"
    Options = SawyerOptions
    backends = ("sim",)

"""Parallel-jaw grasp planning on depth images (thesis §1.2, §1.3; Dex-Net 2.0 defaults in facts.md).

``camera`` holds the pinhole camera model and the grasp records shared by the planner, the ch. 1
tabletop world's depth camera and the ch. 1 grasp method.
"""

"""Mag-Gripper garment grasping (thesis ch. 3, §3.3): the MuJoCo table world and the grasp method."""

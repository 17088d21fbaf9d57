"""The human hand model of the thesis's chapter 5: kinematics, grasp matrices, manipulability of FingerPen and FreeFinger."""

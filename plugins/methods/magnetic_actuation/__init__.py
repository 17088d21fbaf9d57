"""Magnetic actuation of a soft hand (thesis ch. 2): guidance, non-contact lift, degrees of actuation, design sweeps."""

"""The Mag-Gripper (thesis ch. 3): an augmented jaw gripper with an electromagnet, its serial driver and plant model."""

"""Built-in grippers: the Mag-Gripper of ch. 3 (sim, and its firmware over a serial link)."""

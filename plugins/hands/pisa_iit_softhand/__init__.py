"""Pisa/IIT SoftHand: the MuJoCo model (adaptive synergy) and the device plugin (sim and qbAPI serial backends)."""

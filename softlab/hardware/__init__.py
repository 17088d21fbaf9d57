"""Devices, rigs, limits and clocks: what stands between methods and hardware."""

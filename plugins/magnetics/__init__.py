"""Magnetic actuation for soft hands (thesis ch. 2): dipole physics, magnet moments, U-core and funnels.

The science is in :mod:`.physics` (pure, vectorised numpy functions in SI
units: Eqs. 2.1-2.6 and the U-core of §2.2.2); :mod:`.cli` is the
``softlab magnet`` design calculator. Nothing heavy is imported here.
"""

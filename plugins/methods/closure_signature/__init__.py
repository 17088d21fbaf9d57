"""Closure Signature (thesis ch. 1): a soft hand's closing motion as one direction applied at one point.

The science is in :mod:`.model` (the fit of Eq. 1.3 and the polar
decomposition), :mod:`.alignment` (CS- and S-alignment), :mod:`.library`
(closures per hand and their selection for an object) and :mod:`.io`
(motion-capture readers). Nothing heavy is imported here.
"""

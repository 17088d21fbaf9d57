"""Touchscreen sensor: touch samples {t, x, y, stroke, pointer} in CSS px.

`sim`: a virtual writer; `real`: a capture page in the participant's browser.
"""

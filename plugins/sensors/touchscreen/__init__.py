"""Touchscreen sensor: touch samples {t, x, y, stroke, pointer} in CSS px; the `sim` backend is a virtual writer."""

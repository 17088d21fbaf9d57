# Rig of the FingerPen study (thesis ch. 5, §5.4): one touchscreen, a phone.
# sim: the virtual writer (softlab_plugins.methods.fingerpen.writer) draws the touches.
# Touch samples are CSS px (origin top-left, y down); device_pixel_ratio converts to device px.
format: 1
name: ch5_touchscreen
description: A phone-sized touchscreen recording touches at ~50 Hz (CSS px).
backend: sim
devices:
  screen:
    plugin: touchscreen
    options:
      width_px: 390          # CSS px
      height_px: 844         # CSS px
      device_pixel_ratio: 3.0
      rate_hz: 50            # Hz, the thesis's ~50 Hz

# Rig of the Mag-Gripper (thesis ch. 3, §3.2): the gripper alone. sim: the plant model (sim.py) that a
# garment world steps; real: the gripper's ATmega328P firmware over the RN42's Bluetooth serial port
# (pair it, then `rfcomm bind 0 <RN42 address>` on Linux), or the simavr harness's /dev/pts/<N>.
format: 1
name: ch3_mag_gripper
description: Mag-Gripper (jaws 0-13 cm, electromagnet, FSR) on its own.
backend: sim
devices:
  gripper:
    plugin: mag_gripper
    options:
      port: /dev/rfcomm0   # real backend only
      threshold: 300       # FSR counts (~0.4 N on the harness's divider)

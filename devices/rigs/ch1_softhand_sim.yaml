# Rig of the Closure Signature closures (thesis ch. 1, §1.1): a left Pisa/IIT SoftHand (the thesis's
# precision-grasp hand, §1.1.2) closing in free space. sim: the MuJoCo model of devices/hands/.
# real: the qb SoftHand on a serial port (qbAPI, 2 Mbaud); a real run also needs motion capture.
format: 1
name: ch1_softhand_sim
description: Left Pisa/IIT SoftHand in free space (MuJoCo model, adaptive synergy).
backend: sim
devices:
  hand:
    plugin: pisa_iit_softhand
    options:
      side: left
      port: /dev/ttyUSB0     # real backend only; socket://127.0.0.1:PORT (+ allow_emulator: true) for the emulator
      device_id: 1

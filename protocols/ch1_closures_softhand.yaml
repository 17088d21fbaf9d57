# Closure Signatures of the Pisa/IIT SoftHand (thesis §1.1, §1.1.2): each trial closes the left hand in
# free space (heavy wrap: open -> closed; precision: half-closed -> closed, thumb and index points),
# tracks the reference points and computes the CS. Metrics: v_cs_x/y/z, o_h_*_mm, lambda_min,
# residual_mm and, for the precision closure, the angle and distance to the thesis's CS.
# Run: softlab run protocols/ch1_closures_softhand.yaml ; softlab show RUN
format: 1
name: ch1_closures_softhand
description: Free-space closures of the left SoftHand and their Closure Signatures.
rig: ch1_softhand_sim
world:
  plugin: hand_free_space
method:
  plugin: closure_signature
  options:
    hand: pisa_iit_softhand
    rate_hz: 100          # Hz
    ramp_s: 1.0           # s
variables:
  closure:
    levels: [heavy_wrap, precision]
    description: the closing motion
phases:
  - name: closures
    cross: [closure]
    repetitions: 1
streams:
  points:
    rate_hz: 100
    description: reference points t (s), <point>_x/_y/_z (m, wrist frame)
seed: 101

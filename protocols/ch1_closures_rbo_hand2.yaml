# Closure Signatures of the RBO Hand 2 (thesis §1.1.1): heavy wrap (7 chambers; 5 fingertips, 2 palm
# points) and lateral pinch (index, thumb, palm; 4 points), each closed in free space, its CS computed
# and compared with the thesis's (angle, o_h distance; no threshold: the model is not tuned to them).
# Run: softlab run protocols/ch1_closures_rbo_hand2.yaml ; softlab show RUN
format: 1
name: ch1_closures_rbo_hand2
description: Free-space closures of the RBO Hand 2 and their Closure Signatures.
rig: ch1_rbo_hand2_sim
world:
  plugin: hand_free_space
method:
  plugin: closure_signature
  options:
    hand: rbo_hand2
    rate_hz: 100          # Hz
variables:
  closure:
    levels: [heavy_wrap, lateral_pinch]
    description: the closing motion
phases:
  - name: closures
    cross: [closure]
    repetitions: 1
streams:
  points:
    rate_hz: 100
    description: reference points t (s), <point>_x/_y/_z (m, wrist frame)
seed: 102

# Rig of the RBO Hand 2 closures (thesis ch. 1, §1.1.1): the right RBO Hand 2 in free space.
# sim only: softlab's lumped-parameter model (docs/ch1_closure_signature.md lists its assumptions).
format: 1
name: ch1_rbo_hand2_sim
description: Right RBO Hand 2 in free space (MuJoCo lumped-parameter PneuFlex model).
backend: sim
devices:
  hand:
    plugin: rbo_hand2
    options:
      valve_delays: true     # dead times between fingers (thumb 0 ... little 0.20 s)

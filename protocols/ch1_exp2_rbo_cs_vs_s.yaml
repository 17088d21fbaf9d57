# Experiment 2 of thesis ch. 1 (§1.3.3): the RBO Hand 2 on the Sawyer, heavy wraps aligned by its CS
# (CS-alignment, Fig. 1.8: α about a horizontal axis, θ about z) or by the S-alignment baseline (the middle
# finger parallel to the grasp direction). Chips can and cuboid box (prototypical), bowling pin (rolls),
# plastic bowl (hollow) × 10 attempts × {cs, s}. Thesis: CS 90 %, S 42.5 %.
# Simulated (MuJoCo, untuned; the hand model's simulated CS is not the thesis's): docs/ch1_tabletop.md.
# Run: softlab run protocols/ch1_exp2_rbo_cs_vs_s.yaml --headless ; softlab show RUN
format: 1
name: ch1_exp2_rbo_cs_vs_s
description: RBO Hand 2 on a Sawyer, 4 objects x 10 x {CS, S}-alignment (thesis §1.3.3).
rig: ch1_rbo_hand2_tabletop
world:
  plugin: tabletop
  options:
    hand: rbo_hand2
    side: right
method:
  plugin: tabletop_grasp
  options:
    hand: rbo_hand2
    side: right
    closure: heavy_wrap
    force_threshold_n: 3.0      # N
    lift_s: 6.0                 # s
    lift_speed: 0.03            # m/s
variables:
  object:
    levels: [chips_can, cuboid_box, bowling_pin, plastic_bowl]
    description: the Table 1.1 object on the table
  alignment:
    levels: [cs, s]
    description: CS-alignment or the S-alignment baseline
phases:
  - name: exp2
    cross: [object, alignment]
    repetitions: 10
    order: sequential
streams:
  depth: {rate_hz: 1, description: "the depth image (m): one row per image row v, columns u0..u<w-1>"}
  grasp: {rate_hz: 100, description: "wrist x/y/z (m), force fx/fy/fz (N), closure; sim: object x/y/z, lowest point above the table (m)"}
seed: 122

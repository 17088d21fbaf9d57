# Experiment 3 of thesis ch. 1, first part (§1.3.4.1): lateral pinches with the RBO Hand 2 on the Sawyer.
# The CS of the lateral pinch aligned with the planned grasp; the hand descends until its contact with the
# table crosses the force threshold, which starts the closure: the fingers slide on the table and cage the
# object. Strawberry, Lego Duplo piece and small cube × 5. Thesis: 5/5, 5/5, 0/5.
# The second part, precision grasps with the left SoftHand on the LBR iiwa, is
# protocols/ch1_exp3_precision_iiwa.yaml: a protocol has one rig, and the thesis used two set-ups.
# Run: softlab run protocols/ch1_exp3_pinch_precision.yaml --headless ; softlab show RUN
format: 1
name: ch1_exp3_pinch_precision
description: Lateral pinch with the RBO Hand 2 on a Sawyer, 3 small objects x 5 (thesis §1.3.4.1).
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
    alignment: cs
    force_threshold_n: 3.0      # N: here crossed by the table's contact
    lift_s: 6.0                 # s
    lift_speed: 0.03            # m/s
variables:
  closure:
    levels: [lateral_pinch]
    description: the closure of the hand's library (its CS is the one aligned)
  object:
    levels: [strawberry, lego_duplo, small_cube]
    description: the Table 1.1 object on the table
phases:
  - name: lateral_pinch
    cross: [closure, object]
    repetitions: 5
    order: sequential
streams:
  depth: {rate_hz: 1, description: "the depth image (m): one row per image row v, columns u0..u<w-1>"}
  grasp: {rate_hz: 100, description: "wrist x/y/z (m), force fx/fy/fz (N), closure; sim: object x/y/z, lowest point above the table (m)"}
seed: 123

# Experiment 3 of thesis ch. 1, second part (§1.3.4.2): precision grasps with the left Pisa/IIT SoftHand on
# the KUKA LBR iiwa. The CS of the thumb-index precision closure (half-closed -> closed) aligned with the
# planned grasp; the hand pre-shaped half-closed (closed further while its tips still clear the object), at
# the height where its lowest fingertip almost touches the table, then closes. Small cube and small vial
# × 10. Thesis: 7/10, 8/10. The first part (lateral pinch, RBO Hand 2 on the Sawyer) is
# protocols/ch1_exp3_pinch_precision.yaml.
# Run: softlab run protocols/ch1_exp3_precision_iiwa.yaml --headless ; softlab show RUN
format: 1
name: ch1_exp3_precision_iiwa
description: Precision grasp with the left SoftHand on an LBR iiwa, 2 small objects x 10 (thesis §1.3.4.2).
rig: ch1_softhand_left_tabletop_iiwa
world:
  plugin: tabletop
  options:
    hand: pisa_iit_softhand
    side: left
method:
  plugin: tabletop_grasp
  options:
    hand: pisa_iit_softhand
    side: left
    alignment: cs
    fingertip_clearance_m: 0.005  # m: the lowest tip this far above the table when the hand closes
    lift_s: 6.0                   # s
    lift_speed: 0.03              # m/s
variables:
  closure:
    levels: [precision]
    description: the closure of the hand's library (its CS is the one aligned)
  object:
    levels: [small_cube, small_vial]
    description: the Table 1.1 object on the table
phases:
  - name: precision
    cross: [closure, object]
    repetitions: 10
    order: sequential
streams:
  depth: {rate_hz: 1, description: "the depth image (m): one row per image row v, columns u0..u<w-1>"}
  grasp: {rate_hz: 100, description: "wrist x/y/z (m), force fx/fy/fz (N), closure; sim: object x/y/z, lowest point above the table (m)"}
seed: 124

# Experiment 1 of thesis ch. 1 (§1.3.2): top grasps with the right Pisa/IIT SoftHand on the Sawyer, the
# planner's parallel-jaw grasp turned into a heavy wrap by CS-alignment (Fig. 1.8). 11 objects of Table 1.1
# (the chips can, the funnel and the bowling pin lying on their side, footnote 3) × 10 attempts, each at a
# seeded random pose. A trial: depth image, plan, align, above the grasp at a fixed height, descend until the
# wrist force crosses the threshold, close, lift 6 s at 3 cm/s; success: held during the whole lift.
# Thesis: 97/110. Simulated (MuJoCo, untuned): docs/ch1_tabletop.md.
# Run: softlab run protocols/ch1_exp1_softhand.yaml --headless ; softlab show RUN
format: 1
name: ch1_exp1_softhand
description: Right SoftHand on a Sawyer, 11 objects x 10 top grasps, CS-alignment (thesis §1.3.2).
rig: ch1_softhand_tabletop
world:
  plugin: tabletop
  options:
    hand: pisa_iit_softhand
    side: right
method:
  plugin: tabletop_grasp
  options:
    hand: pisa_iit_softhand
    side: right
    closure: heavy_wrap
    alignment: cs
    force_threshold_n: 3.0      # N, wrist force that ends the descent
    lift_s: 6.0                 # s (§1.3.2)
    lift_speed: 0.03            # m/s (§1.3.2)
variables:
  object:
    levels: [chips_can, cuboid_box, sugar_box, pudding_box, funnel, bowling_pin, big_funnel, plastic_bowl,
             hollow_box, plastic_toy, teddy_bear]
    description: the Table 1.1 object on the table
phases:
  - name: exp1
    cross: [object]
    repetitions: 10
    order: sequential
streams:
  depth: {rate_hz: 1, description: "the depth image (m): one row per image row v, columns u0..u<w-1>"}
  grasp: {rate_hz: 100, description: "wrist x/y/z (m), force fx/fy/fz (N), closure; sim: object x/y/z, lowest point above the table (m)"}
seed: 121

# Mag-Gripper, garments (thesis §3.3.2, Table 3.2): T-shirt 125 g 0.4 mm, pullover 266 g 0.7 mm, bib 43 g
# 1.3 mm, towel 148 g 2.5 mm, each with the 1.8 cm plate; 4 cm above the target, descend until the FSR
# senses the contact, close, lift 20 cm. The thesis: 5/5, 5/5, 5/5, 4/5 successes, attraction distance 6, 5,
# 3, 2 mm. Simulated in MuJoCo (mag_gripper_table: the fabric's thickness is part of the magnet's gap,
# its weight hangs from the plate; untuned). The suite runs 1 repetition; the thesis's 5:
# `softlab run protocols/ch3_garments.yaml --headless`. Tables: softlab show RUN.
format: 1
name: ch3_garments
description: Mag-Gripper grasps of four garments by a 1.8 cm plate (MuJoCo, untuned).
rig:
  name: ch3_mag_gripper_table
  description: the Mag-Gripper on a velocity-controlled mount over the garment table (sim)
  devices:
    gripper:
      plugin: mag_gripper
      options: {threshold: 300}       # FSR counts (~0.4 N)
    arm:
      plugin: velocity_arm
    plate:
      plugin: mocap_pose
      options: {body: plate}           # sim only: the fabric over the plate (the target)
    garment:
      plugin: mocap_pose
      options: {body: garment_lowest}  # sim only: the garment's lowest point (success)
world:
  plugin: mag_gripper_table
  options:
    plate_side_mm: 18
    placement_noise_mm: 2              # mm, σ of the garment's x/y per trial
method:
  plugin: mag_gripper_grasp
  options:
    approach_m: 0.04                   # m above the target
    lift_m: 0.20                       # m
variables:
  garment:
    levels: [tshirt, pullover, bib, towel]
    description: Table 3.2's garments (weight and thickness in the world)
phases:
  - name: garments
    cross: [garment]
    repetitions: 5
    order: sequential
streams:
  grasp:
    rate_hz: 100
    description: mount x/y/z, face z, plate x/y/z (m), fsr (counts), opening (m), magnet (0/1)
seed: 304

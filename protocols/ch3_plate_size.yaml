# Mag-Gripper, plate size (thesis §3.3.1, Table 3.1): a T-shirt with an embedded steel plate of 1.0, 1.8 or
# 2.5 cm; the gripper 4 cm above the target, descend until the FSR senses the contact, close, lift 20 cm.
# The thesis: 8/10, 9/10, 9/10 successes, contact-mark radius 15.1, 21.2, 24.5 mm. Simulated in MuJoCo
# (the mag_gripper_table world: the magnet's pull by the U-core law of §2.2.2, untuned); the trial's
# placement noise (σ 2 mm) stands for where the garment lies. The suite runs 2 repetitions
# (repetitions=2); the thesis's 10: `softlab run protocols/ch3_plate_size.yaml --headless`.
# Tables: softlab show RUN; docs/ch3_mag_gripper.md sets them beside Table 3.1.
format: 1
name: ch3_plate_size
description: Mag-Gripper grasps of a T-shirt by plates of 1.0, 1.8 and 2.5 cm (MuJoCo, untuned).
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
    garment: tshirt
    placement_noise_mm: 2              # mm, σ of the garment's x/y per trial
method:
  plugin: mag_gripper_grasp
  options:
    approach_m: 0.04                   # m above the target
    lift_m: 0.20                       # m
variables:
  plate_side_mm:
    levels: [10, 18, 25]
    description: side of the square plate (mm)
phases:
  - name: plate_size
    cross: [plate_side_mm]
    repetitions: 10
    order: sequential
streams:
  grasp:
    rate_hz: 100
    description: mount x/y/z, face z, plate x/y/z (m), fsr (counts), opening (m), magnet (0/1)
seed: 303

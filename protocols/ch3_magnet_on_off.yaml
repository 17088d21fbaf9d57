# Mag-Gripper with and without the electromagnet (thesis §3.3.3): the same grasp of the T-shirt by the
# 1.8 cm plate, 10 times with the magnet on during pre-grasping and 10 times with it off (the face then
# has to touch the plate for the FSR to sense it). Measured as the thesis did with paint on the tips: the
# distance between the jaw marks (thesis ~5 cm with, ~10 cm without), the fabric caught between the jaws
# and a wrinkle measure, from the cloth's mesh (measures.py; docs/ch3_mag_gripper.md). MuJoCo
# (mag_gripper_table), untuned. The suite runs 1 repetition. Run: softlab run protocols/ch3_magnet_on_off.yaml --headless
format: 1
name: ch3_magnet_on_off
description: Mag-Gripper grasps with and without the electromagnet (MuJoCo, untuned).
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
    cloth:
      plugin: cloth_view               # sim only: the cloth's mesh and the tips (the jaw marks, fabric caught, wrinkles)
world:
  plugin: mag_gripper_table
  options:
    garment: tshirt
    plate_side_mm: 18
    placement_noise_mm: 2              # mm, σ of the garment's x/y per trial
method:
  plugin: mag_gripper_grasp
  options:
    descend_limit_m: 0.002             # m: without the pull the face must press the plate for the FSR
variables:
  magnet:
    levels: ["on", "off"]
    description: the electromagnet during pre-grasping
phases:
  - name: magnet
    cross: [magnet]
    repetitions: 10
    order: sequential
streams:
  grasp:
    rate_hz: 100
    description: mount x/y/z, face z, plate x/y/z (m), fsr (counts), opening (m), magnet (0/1)
seed: 305

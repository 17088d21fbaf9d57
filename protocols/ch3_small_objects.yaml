# Mag-Gripper, common small objects with ferromagnetic parts (thesis §3.3.5): a small box and a comb with the
# 1 cm plate on top (on the comb's handle), a hair barrette whose iron is a 5 mm spring, a steel paper clip;
# 4 cm above the object, descend until the FSR senses the contact, close, lift 20 cm. The thesis: 12 attempts
# over two boxes, a comb, barrettes and paper clips, 12/12 (the split is not given: 3 each here). Sizes and
# masses the thesis does not give are chosen in plugins/methods/mag_gripper_grasp/objects.py. MuJoCo
# (mag_gripper_table: each object a rigid body, the magnet pulls its iron, the jaws pinch it), untuned.
# The suite runs 1 repetition. Run: softlab run protocols/ch3_small_objects.yaml --headless; softlab show RUN.
format: 1
name: ch3_small_objects
description: Mag-Gripper grasps of a box, a comb, a barrette and a paper clip (MuJoCo, untuned).
rig:
  name: ch3_mag_gripper_table
  description: the Mag-Gripper on a velocity-controlled mount over the table (sim)
  devices:
    gripper:
      plugin: mag_gripper
      options: {threshold: 300}       # FSR counts (~0.4 N)
    arm:
      plugin: velocity_arm
    plate:
      plugin: mocap_pose
      options: {body: plate}           # sim only: the top of the object's iron (the target)
    garment:
      plugin: mocap_pose
      options: {body: garment_lowest}  # sim only: the object's lowest point (success)
world:
  plugin: mag_gripper_table
  options:
    placement_noise_mm: 2              # mm, σ of the object's x/y per trial
method:
  plugin: mag_gripper_grasp
  options:
    approach_m: 0.04                   # m above the target
    lift_m: 0.20                       # m
variables:
  object:
    levels: [box, comb, barrette, paper_clip]
    description: §3.3.5's objects (objects.py)
phases:
  - name: objects
    cross: [object]
    repetitions: 3
    order: sequential
streams:
  grasp:
    rate_hz: 100
    description: mount x/y/z, face z, plate x/y/z (m), fsr (counts), opening (m), magnet (0/1)
seed: 307

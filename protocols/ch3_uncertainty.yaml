# Mag-Gripper, uncertainty on the target (thesis §3.3.4): the target estimate 1 cm off along x, then
# along y, 10 grasps each, with and without the blind grasp of §3.4.4 (the square pattern about the
# estimate when the descent brings no contact). The thesis: 7/10 attracted, 3 not sensed. T-shirt,
# 1.8 cm plate; MuJoCo (mag_gripper_table), untuned. The suite runs 1 repetition.
# Run: softlab run protocols/ch3_uncertainty.yaml --headless ; softlab show RUN
format: 1
name: ch3_uncertainty
description: Mag-Gripper grasps with a 1 cm error of the target estimate, with and without the blind grasp.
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
      options: {body: plate}           # sim only: the fabric over the plate (the true target)
    garment:
      plugin: mocap_pose
      options: {body: garment_lowest}  # sim only: the garment's lowest point (success)
world:
  plugin: mag_gripper_table
  options:
    garment: tshirt
    plate_side_mm: 18
    placement_noise_mm: 2              # mm, σ of the garment's x/y per trial
method:
  plugin: mag_gripper_grasp
  options:
    blind_side_mm: 10                  # mm, the square's side
variables:
  error_x_mm:
    levels: [10, 0]
    description: error of the estimate along x (mm)
  error_y_mm:
    levels: [0, 10]
    description: error of the estimate along y (mm)
  blind_grasp:
    levels: ["on", "off"]
    description: the blind grasp when no contact comes
phases:
  - name: error_x
    cross: [error_x_mm, error_y_mm, blind_grasp]
    levels: {error_x_mm: [10], error_y_mm: [0]}
    repetitions: 10
    order: sequential
  - name: error_y
    cross: [error_x_mm, error_y_mm, blind_grasp]
    levels: {error_x_mm: [0], error_y_mm: [10]}
    repetitions: 10
    order: sequential
streams:
  grasp:
    rate_hz: 100
    description: mount x/y/z, face z, plate x/y/z (m), fsr (counts), opening (m), magnet (0/1)
seed: 306

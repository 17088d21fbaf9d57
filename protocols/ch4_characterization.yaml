# Cooperative grasping, characterization experiments (thesis §4.4.1, Fig. 4.7): one skilled operator moves
# a 33 × 25 × 15 cm, 0.5 kg box with the robot: i) 50 cm along x (lateral), ii) 50 cm up along y,
# iii) 50 cm towards the operator along z; 5 trials per task with each controller (SP: Alg. 1, EP: Alg. 2),
# keeping the other coordinates as constant as comfort allows. Frame: x right, y up, z towards the operator.
# Tables: softlab show RUN (diff and maxstd as in Fig. 4.7).
format: 1
name: ch4_characterization
description: Skilled operator, three 50 cm translations, SP vs EP, 5 trials each.
rig: ch4_sawyer_ft
world:
  plugin: cooperative_transport_world
  options:
    box: {size: [0.33, 0.25, 0.15], mass: 0.5}     # m, kg
    patch: {size: [0.10, 0.10]}                     # m, the plate
method:
  plugin: cooperative_transport
  options:
    rate_hz: 1000                                   # Hz
    controller: {patch: [0.10, 0.10]}               # m, must be the world's plate
    timeout_s: 90                                   # s
variables:
  task:
    levels: [x, y, z]
    description: i) along x, ii) along y (vertical), iii) along z
  controller:
    levels: [sp, ep]
    description: Single Point (Alg. 1) or Extended Patch (Alg. 2)
participants:
  kind: virtual
  count: 1
  model: {skill: skilled}
blinding:
  variables: [controller]
phases:
  - name: characterization
    cross: [task, controller]
    repetitions: 5
    order: sequential
    instructions: Move the box 50 cm along the task's axis with the robot, keeping the other coordinates constant.
metrics:
  - plugin: cooperative_transport_metrics
streams:
  wrench: {rate_hz: 100, description: "F/T reading at the patch centre, plate frame (N, N·m)"}
  twist: {rate_hz: 100, description: "commanded twist, base frame (m/s, rad/s)"}
  plate: {rate_hz: 100, description: "plate position (m) and rotation vector (rad)"}
  status: {rate_hz: 100, description: "moving flag, f_n (N), p_min (Pa), faults"}
  box: {rate_hz: 100, description: "sim box position (m), detachment angles (rad), placement error, corners in contact"}
safety:
  max_linear_velocity: 0.25     # m/s
  max_angular_velocity: 0.6     # rad/s
  max_force: 60                 # N
faults: {policy: retry, retries: 1}

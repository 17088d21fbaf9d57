# Cooperative grasping, pick-and-place experiments (thesis §4.4.2): 10 naive participants move a
# 36.5 × 34 × 11 cm, 0.4 kg box to a target 27 cm below, 47 cm to the right and rotated 35° about the
# vertical, keeping at least one plate corner in contact. Training: 2 EP + 2 SP alternately; test: one
# each. Half of the participants start with EP (alternating counterbalance). Blind to the method: the
# participant sees codes, not sp/ep. Tables: softlab show RUN (Table 4.1, 4.2, paired comparisons, SPARC).
format: 1
name: ch4_pick_and_place
description: Ten naive participants, pick-and-place with rotation, SP vs EP, training then test.
rig: ch4_sawyer_ft
world:
  plugin: cooperative_transport_world
  options:
    box: {size: [0.365, 0.34, 0.11], mass: 0.4}    # m, kg
    patch: {size: [0.10, 0.10]}                     # m
method:
  plugin: cooperative_transport
  options:
    rate_hz: 1000                                   # Hz
    task: pick_and_place
    controller: {patch: [0.10, 0.10]}               # m, must be the world's plate
    timeout_s: 150                                  # s
variables:
  controller:
    levels: [ep, sp]
    description: Extended Patch (Alg. 2) or Single Point (Alg. 1)
participants:
  kind: virtual
  count: 10
  model: {skill: naive}
counterbalance:
  variable: controller
  scheme: alternating
blinding:
  variables: [controller]
phases:
  - name: training
    cross: [controller]
    repetitions: 2
    order: alternating
    practice: true
    instructions: Move the box from the start to the target with the robot, precisely and fast, without losing contact.
  - name: test
    cross: [controller]
    repetitions: 1
    order: alternating
    instructions: Move the box from the start to the target with the robot, precisely and fast, without losing contact.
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

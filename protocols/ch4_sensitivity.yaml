# Sensitivity of the ch. 4 simulation to the parameters the thesis does not give (K_f, K_m,SP, K_m,EP,
# k_mb, mu, f_min/f_max, plate size): the base protocol of the sweep in
# softlab_plugins.methods.cooperative_grasp.transport_sweep, which runs it once per parameter value as a
# campaign (softlab.engine.campaign) with dotted-key overrides, e.g.
#   method.options.controller.k_f: 0.04
# One skilled operator, the characterization box, task i) (50 cm along x) and the pick-and-place motion
# (27 cm down, 47 cm right, 35° about the vertical), one trial per task and controller.
# Run: python -m softlab_plugins.methods.cooperative_grasp.transport_sweep --store sweep.sqlite
format: 1
name: ch4_sensitivity
description: Base run of the ch. 4 sensitivity sweep (one skilled operator, two tasks, SP and EP).
rig: ch4_sawyer_ft
world:
  plugin: cooperative_transport_world
  options:
    box: {size: [0.33, 0.25, 0.15], mass: 0.5}     # m, kg
    patch: {size: [0.10, 0.10]}                     # m
method:
  plugin: cooperative_transport
  options:
    rate_hz: 1000                                   # Hz
    controller: {patch: [0.10, 0.10]}               # m, must be the world's plate
    timeout_s: 120                                  # s
variables:
  task:
    levels: [x, pick_and_place]
  controller:
    levels: [sp, ep]
participants:
  kind: virtual
  count: 1
  model: {skill: skilled}
phases:
  - name: sweep
    cross: [task, controller]
    repetitions: 1
    order: sequential
metrics:
  - plugin: cooperative_transport_metrics
safety:
  max_linear_velocity: 0.25     # m/s
  max_angular_velocity: 0.6     # rad/s
  max_force: 60                 # N
faults: {policy: skip, retries: 0}

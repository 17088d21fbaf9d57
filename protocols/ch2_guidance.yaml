# Magnetic guidance (thesis §2.2.1, Figs. 2.2-2.3) on the simulated RBO Hand 2: the index finger at
# 10 kPa carries an electromagnet at its node 8 (the fingertip: N = 1200, i = 0.41 A, S = 133 mm²);
# an N52 cylinder (10 x 5 mm, B_r = 1 T as the thesis takes it) marks the target, displaced by
# [25, 10, 4] mm from where the finger rests (fingertip frame: closing path, sideways, out of the tip).
# With the current off the finger stays put; on, the magnets should pull the tip to the target.
# mug_handle: the finger closes towards a handle 10 mm to the side of its path (Fig. 2.3).
# Untuned; results beside the thesis's figures in docs/ch2_magnetics.md.
# Run: softlab run protocols/ch2_guidance.yaml --headless ; softlab show RUN
format: 1
name: ch2_guidance
description: Magnetic guidance of a fingertip to a target and into a mug handle (RBO Hand 2, MuJoCo).
rig:
  name: ch2_sim
  description: no devices; the world simulates the hand and its magnets
  devices: {}
world:
  plugin: magnetic_hand
  options:
    lateral_ratio: 4            # sideways / bending stiffness of a finger carrying a magnet
method:
  plugin: magnetic_actuation
  options:
    pressure_kpa: 10            # kPa
    displacement_mm: [25, 10, 4]
    duration_s: 3               # s, after the current is switched on
variables:
  scenario:
    levels: [guidance, mug_handle]
  current:
    levels: [0.0, 0.41]         # A: off (the control) and the thesis's current
phases:
  - name: guidance
    cross: [scenario, current]
    repetitions: 1
    order: sequential
streams:
  trajectory:
    rate_hz: 100
    description: t (s), tip p1_x/y/z and target p2_x/y/z (m, wrist frame), distance (m), force f_x/y/z (N)
seed: 201

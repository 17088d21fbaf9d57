# Degrees of actuation (thesis §2.3.1, Figs. 2.6-2.8; §2.4): electromagnets at node 8 of the index and
# middle fingers (N = 1200, i = 0.41 A, S = 133 mm²), moments along the fingers' sideways axis
# (N-S-N-S), the fingertips 28 mm apart. Adduction: both currents as they are; abduction: the middle
# finger's reversed (the thesis reaches 43 mm); the asymmetric case bends the middle finger 5 kPa more,
# the configuration §2.4 warns may end in an adduction. The coil alone (core_length_mm 0, facts.md's
# 0.065 A·m²) and with a 10 mm iron-silicon core (B_r 0.49 T: 0.58 A·m²); the thesis gives no core size.
# Run: softlab run protocols/ch2_doa.yaml --headless ; softlab show RUN
format: 1
name: ch2_doa
description: Finger adduction and abduction by fingertip electromagnets (RBO Hand 2, MuJoCo).
rig:
  name: ch2_sim
  description: no devices; the world simulates the hand and its magnets
  devices: {}
world:
  plugin: magnetic_hand
  options:
    lateral_ratio: 4            # sideways / bending stiffness of the fingers carrying magnets
method:
  plugin: magnetic_actuation
  options:
    pressure_kpa: 0             # kPa: the open hand of Fig. 2.8a
    initial_gap_mm: 28          # mm
    abduction_gap_mm: 43        # mm, the thesis's
    tolerance_mm: 2             # mm
    duration_s: 3               # s
variables:
  scenario:
    levels: [adduction, abduction, abduction_asymmetric]
  core_length_mm:
    levels: [0, 10]             # mm
phases:
  - name: doa
    cross: [core_length_mm, scenario]
    repetitions: 1
    order: sequential
streams:
  trajectory:
    rate_hz: 100
    description: t (s), index tip p1_x/y/z and middle tip p2_x/y/z (m), distance (m), force on index f_x/y/z (N)
seed: 203

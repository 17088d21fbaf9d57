# Non-contact manipulation (thesis §2.2.2, Fig. 2.5): the palm's electromagnet at node 4 (N = 1200,
# i = 0.41 A) and the comb (5 x 15 x 0.3 cm, 25 g) on a table 8 cm below. Two force models: the
# U-core of §2.2.2 on a soft plate (A_g = 1 cm²) and the dipole pair (the palm's coil and the
# comb's N52 10 x 5 mm cylinder at its middle). The thesis's numbers do not lift it at 8 cm
# (U-core: 0.48 % of the weight); the 5 mm gap shows the simulation lifting it once the force wins.
# The metrics say what would lift it: lift_gap_mm (the gap) and lift_current_a (the current at 8 cm).
# Run: softlab run protocols/ch2_noncontact.yaml --headless ; softlab show RUN
format: 1
name: ch2_noncontact
description: Lifting a comb with the palm's electromagnet (RBO Hand 2, MuJoCo) - U-core and dipole models.
rig:
  name: ch2_sim
  description: no devices; the world simulates the hand, the comb and the magnets
  devices: {}
world:
  plugin: magnetic_hand
method:
  plugin: magnetic_actuation
  options:
    scenario: noncontact
    turns: 1200
    current: 0.41               # A
    gap_area_cm2: 1             # cm²
    duration_s: 1.0             # s
variables:
  force_model:
    levels: [ucore, dipole]
  gap_mm:
    levels: [80, 5]             # mm: the thesis's table distance, and one below the U-core's 5.57 mm
phases:
  - name: lift
    cross: [force_model, gap_mm]
    repetitions: 1
    order: sequential
streams:
  trajectory:
    rate_hz: 100
    description: t (s), comb p1_x/y/z and palm node 4 p2_x/y/z (m), distance (m), force f_x/y/z (N, dipole)
seed: 202

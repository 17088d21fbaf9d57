# Design chart of magnetic guidance (thesis §2.2.1, §2.4): the probability that the fingertip's
# electromagnet reaches the target's permanent magnet, over the current, the turns, the magnet's grade
# and size and the displacement |r| (direction [25, 10, 4] mm, Monte-Carlo error 3 mm per axis, 32
# draws per design, seeded by the trial). A cheap model, not MuJoCo: the damped dynamics of Eq. 2.2 for
# the fingertip with the RBO Hand 2 model's own stiffness, mass and damping (docs/ch2_magnetics.md).
# Run: softlab run protocols/ch2_design_sweep.yaml --headless ; softlab magnet chart RUN --out chart.png
# On a cluster: the campaign executor `dask` (docs/engine.md).
format: 1
name: ch2_design_sweep
description: P(guidance succeeds) over electromagnet current/turns and magnet grade/size/displacement.
rig:
  name: ch2_sweep
  description: no devices (a computation)
  devices: {}
method:
  plugin: magnetic_design_sweep
  options:
    coil_area_mm2: 133          # mm²
    spread_mm: 3                # mm, per axis
    samples: 32                 # Monte-Carlo draws per design
    lateral_ratio: 4
    duration_s: 0.6             # s
variables:
  current:
    levels: [0.1, 0.41, 1.0]            # A
  turns:
    levels: [600, 1200]
  grade:
    levels: [N35, N52_thesis, N52]      # B_r 1.17, 1.0 (the thesis's), 1.42 T
  magnet:
    levels: ["10x5", "10x2", "5x5"]     # cylinder diameter x height, mm
  displacement_mm:
    levels: [20, 27.2, 35]              # mm, |r| (27.2: the thesis's [25, 10, 4])
phases:
  - name: sweep
    cross: [current, turns, grade, magnet, displacement_mm]
    repetitions: 1
    order: sequential
streams:
  design:
    rate_hz: 1
    description: one row per design - p_success, moment_em (A·m²), moment_pm (A·m²), force_start_mN, samples
seed: 204

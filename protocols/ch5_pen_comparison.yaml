# FingerPen vs Pen (thesis §5.5, "Additional investigation"): 15 further participants with a capacitive
# stylus do the workspace and precision tasks (training figures first to get used to the pen, then three
# instances of each evaluation figure). Between groups: compare this run's pen group with the FingerPen
# group of ch5_exp1_workspace / ch5_exp2_precision using independent t-tests, e.g.
#   softlab compare EXP1_RUN PEN_RUN --metric width --between posture --levels fingerpen,pen
format: 1
name: ch5_pen_comparison
description: Stylus group (15 participants) for an independent-groups comparison with the FingerPen group.
rig: ch5_touchscreen
method:
  plugin: fingerpen_study
  options:
    posture: pen
variables:
  posture:
    levels: [pen]
    between: true
    description: the stylus group (compared between groups with the FingerPen group of another run)
  figure:
    levels: [house, three, boat, ciao, triangle, ellipse, quadrangle, puzzle]
participants:
  kind: virtual
  # pseudonyms distinct from the main study's P01..P25: a different group of people
  ids: [S01, S02, S03, S04, S05, S06, S07, S08, S09, S10, S11, S12, S13, S14, S15]
  # The stylus writer: a narrower, slower, more precise writer than the free finger (the thesis's
  # expectation for a tool, §5.5), as round assumptions; not fitted.
  model:
    postures:
      pen: {size_x: 0.85, size_y: 0.95, speed: 0.8, noise: 0.8, pointer: pen}
      fingerpen: {size_x: 0.93, size_y: 0.93, speed: 0.85, noise: 0.85, unfamiliar: 0.5}
      freefinger: {}
phases:
  - name: training
    levels: {figure: [house, three, boat]}
    cross: [figure]
    repetitions: 1
    practice: true
  - name: workspace
    levels: {figure: [ciao]}
    cross: [figure]
    repetitions: 1
  - name: precision
    levels: {figure: [triangle, ellipse, quadrangle, puzzle]}
    cross: [figure]
    repetitions: 3
    order: alternating
streams:
  touch:
    rate_hz: 50
    description: touches t (s), x, y (CSS px), stroke, pointer
seed: 2206

# FingerPen Experiment 1, workspace (thesis §5.4.1): each participant writes "CIAO" in capitals inside
# a box once with the FingerPen and once with the FreeFinger; metrics: the text's bounding-box width and
# height (CSS px) and the time from first touch to lift (s).
# Analyse: softlab compare RUN --metric height --within posture --paired-by participant
format: 1
name: ch5_exp1_workspace
description: Write CIAO in a box with FingerPen and FreeFinger; bounding box of the text.
rig: ch5_touchscreen
method:
  plugin: fingerpen_study
variables:
  posture:
    levels: [fingerpen, freefinger]
    description: hand posture (FingerPen, or the free index finger)
  figure:
    levels: [ciao]
    description: the stimulus (one level; recorded so runs combine with the pen group's)
participants:
  kind: virtual
  count: 25
  # The virtual writer (see docs/ch5_fingerpen_study.md). The posture multipliers below are the thesis's
  # model-based hypothesis (§5.3, §5.5: FingerPen writes smaller, more precisely, more slowly) as round
  # assumptions, not fitted to its results. Set every posture to {} for the null writer.
  model:
    postures:
      fingerpen: {size_x: 0.93, size_y: 0.93, speed: 0.85, noise: 0.85, unfamiliar: 0.5}
      freefinger: {}
counterbalance:
  variable: posture
  scheme: alternating
phases:
  - name: workspace
    cross: [posture, figure]
    repetitions: 1
    instructions: Write CIAO in capital letters inside the box.
streams:
  touch:
    rate_hz: 50
    description: touches t (s), x, y (CSS px), stroke, pointer
seed: 2205

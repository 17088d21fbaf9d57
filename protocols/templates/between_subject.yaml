# Template: a between-subject comparison (each participant uses one instrument) with a
# within-subject figure factor. Built on the FingerPen study of the thesis's ch. 5.
format: 1
name: template_between_subject
description: FingerPen vs stylus between groups; three figures traced by everyone.
rig: ch5_touchscreen

method:
  plugin: fingerpen_study
  options:
    posture_variable: posture   # the method reads the posture from this variable
    figure_variable: figure

variables:
  posture:
    levels: [fingerpen, pen]
    between: true               # each participant gets one level: seeded, balanced groups
  figure:
    levels: [triangle, ellipse, quadrangle]

participants:
  kind: virtual
  count: 12                     # a multiple of the 2 groups keeps them equal (6 and 6)

counterbalance: {variable: figure, scheme: latin_square}   # 3 levels: 6 orders (doubled square)
                                                           # within each group: 12 = 2 groups x 6

phases:
  - name: warmup
    cross: []                   # no crossed variable: figure needs exactly one level
    levels: {figure: [triangle]}
    practice: true
  - name: precision
    repetitions: 3
    order: blocked              # figure blocks in the participant's Latin-square order

metrics:
  - plugin: tracing_error
  - plugin: completion_time

streams:
  touch: {rate_hz: 50, description: "touches t (s), x, y (CSS px), stroke, pointer"}

seed: 11

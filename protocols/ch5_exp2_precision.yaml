# FingerPen Experiment 2, precision (thesis §5.4.2): displaced copies of figures traced with FingerPen
# and FreeFinger, alternately, 3 instances per figure and posture. Pre-training: triangle and ellipse;
# training (FingerPen only): house, three, boat until the participant feels at ease (the operator says
# ready; three per figure recommended); post-training: quadrangle and puzzle piece. Metrics: mean, max and
# std of the nearest-neighbour error (CSS px) and time (s). The questionnaire FP1–FP4, C1–C4 (§5.4.3)
# closes each participant's session.
# Analyse: softlab compare RUN --metric mean_err --within posture --paired-by participant
format: 1
name: ch5_exp2_precision
description: Trace displaced copies of figures with FingerPen and FreeFinger, before and after training.
rig: ch5_touchscreen
method:
  plugin: fingerpen_study
variables:
  posture:
    levels: [fingerpen, freefinger]
  figure:
    levels: [triangle, ellipse, house, three, boat, quadrangle, puzzle]
participants:
  kind: virtual
  count: 25
  # Same virtual writer as Experiment 1 (see its comments).
  model:
    postures:
      fingerpen: {size_x: 0.93, size_y: 0.93, speed: 0.85, noise: 0.85, unfamiliar: 0.5}
      freefinger: {}
counterbalance:
  variable: posture
  scheme: alternating
phases:
  - name: pre_training
    levels: {figure: [triangle, ellipse]}
    cross: [figure, posture]
    repetitions: 3
    order: alternating
    instructions: Trace the figure starting from the hollow circle, FingerPen and FreeFinger alternately.
  - name: training
    levels: {figure: [house, three, boat], posture: [fingerpen]}
    cross: [figure]
    repetitions: 5
    order: alternating
    practice: true
    gate: {until: operator_ready, min_trials: 9, max_trials: 15}
    instructions: FingerPen only. Trace house, three and boat until you feel at ease (three each recommended).
  - name: post_training
    levels: {figure: [quadrangle, puzzle]}
    cross: [figure, posture]
    repetitions: 3
    order: alternating
    instructions: Trace the figure starting from the hollow circle, FingerPen and FreeFinger alternately.
streams:
  touch:
    rate_hz: 50
    description: touches t (s), x, y (CSS px), stroke, pointer
questionnaires:
  - name: user_experience
    when: end_of_participant
    items:
      - {id: FP1, type: categorical, text: I felt difficult to keep the FP configuration,
         choices: [at the beginning, during all the experiments, "no"]}
      - {id: FP2, type: categorical, text: The difficulty I felt was especially,
         choices: [mental, physical, both mental and physical, not relevant]}
      - {id: FP3, type: categorical, text: The training for FingerPen was,
         choices: [very useful, quite useful, a little useful, not useful]}
      - {id: FP4, type: categorical, text: Keeping the hand in the FingerPen configuration was,
         choices: [natural, artificial, neutral]}
      - {id: C1, type: bipolar, points: 5, anchors: [FingerPen, FreeFinger],
         text: I believe that I was more precise while using...}
      - {id: C2, type: bipolar, points: 5, anchors: [FingerPen, FreeFinger],
         text: I believe I had a greater control of the hand motions while using...}
      - {id: C3, type: bipolar, points: 5, anchors: [FingerPen, FreeFinger],
         text: I found more pleasing the experience with...}
      - {id: C4, type: bipolar, points: 5, anchors: [FingerPen, FreeFinger],
         text: I believe that the configuration inducing the most errors while tracing was...}
seed: 2205

# Template: a within-subject comparison of two conditions, counterbalanced and blinded,
# with a gated training phase, a randomised test phase and a closing questionnaire.
# Built on the cooperative transport method of the thesis's ch. 4 (SP vs EP); swap the
# method, rig and variables for your own study. docs/protocols.md describes every key.
format: 1
name: template_within_subject
description: Two controllers compared within subjects; training until three successes in a row.

rig: ch4_sawyer_ft              # a rig name, a path relative to this file, or an inline rig mapping
# backend: real                 # uncomment to run on the real rig (or pass --backend real)

world:                          # the simulated world (ignored on a real rig)
  plugin: cooperative_transport_world
  options:
    box: {size: [0.33, 0.25, 0.15], mass: 0.5}   # m, kg
    patch: {size: [0.10, 0.10]}                  # m

method:
  plugin: cooperative_transport
  options:
    rate_hz: 1000                                # Hz, control rate
    controller: {patch: [0.10, 0.10]}            # m, the world's plate
    timeout_s: 90                                # s

variables:
  controller:                   # the condition compared; the method reads its level per trial
    levels: [ep, sp]
    description: Extended Patch (Alg. 2) or Single Point (Alg. 1)
  task:
    levels: [x, y, z]
    description: direction of the 50 cm translation

participants:
  kind: virtual                 # or human: then use pseudonymous ids, never names
  count: 8                      # P01..P08; a multiple of 2 keeps the Latin square below balanced
  model: {skill: naive}         # options of the method's virtual participant model

counterbalance:
  variable: controller
  scheme: latin_square          # alternating | latin_square | none

blinding:
  variables: [controller]
  codes: auto                   # seeded letter codes; or a mapping such as {ep: K, sp: Q}

phases:
  - name: training
    cross: [controller]         # task is not crossed here, so it gets exactly one level:
    levels: {task: [x]}
    repetitions: 1              # one round = one trial per controller
    order: alternating          # EP SP EP SP ... (or SP EP ... by the counterbalancing)
    practice: true
    gate: {until: successes_in_row, k: 3, max_trials: 12}   # required: one round (2 trials)
    instructions: Move the box with the robot, keeping at least one plate corner in contact.
  - name: test
    cross: [controller, task]   # 2 x 3 cells
    repetitions: 2
    order: random               # seeded shuffle per participant
    instructions: Move the box 50 cm along the shown axis, keeping the other coordinates constant.

success: {plugin: result}       # the method's own verdict; `operator` asks the operator instead
metrics:
  - plugin: cooperative_transport_metrics

streams:                        # what is recorded, at which rate
  wrench: {rate_hz: 100, description: "F/T at the patch centre, plate frame (N, N·m)"}
  twist: {rate_hz: 100, description: "commanded twist, base frame (m/s, rad/s)"}

safety:                         # enforced between the method and the devices (SI units)
  max_linear_velocity: 0.25     # m/s
  max_angular_velocity: 0.6     # rad/s
  max_force: 60                 # N

faults: {policy: retry, retries: 1}   # retry | skip | pause | abort, after the rig's safe state

questionnaires:
  - name: preference
    when: end_of_participant    # end_of_participant | end_of_phase (with phase:) | end_of_run
    items:
      - {id: Q1, type: bipolar, points: 5, anchors: [first method, second method],
         text: "Which method felt easier to guide?"}
      - {id: Q2, type: likert, points: 7, anchors: [not at all, very much],
         text: "I felt in control of the box."}
      - {id: Q3, type: text, text: "Anything else?"}

seed: 1                         # run seed: same seed, same schedule (softlab plan --seed N)

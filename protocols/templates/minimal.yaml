# The smallest useful protocol: one method, one rig, one phase.
# Copy it, then: softlab validate my.yaml && softlab plan my.yaml && softlab run my.yaml
# Every key is described in docs/protocols.md; `softlab schema` prints the format for editors.
format: 1                       # protocol format version (required)
name: minimal_tracing           # letters, digits, _ . - ; starts with a letter
rig: ch5_touchscreen            # devices/rigs/ch5_touchscreen.yaml, searched from this file upwards
method:
  plugin: fingerpen_study       # `softlab plugins --kind method` lists the methods and their options
  options:
    figure: triangle            # the stimulus, as there is no figure variable here
participants: {count: 3}        # virtual participants P01, P02, P03
phases:
  - name: test
    repetitions: 3              # trials per cell; no variables, so one cell: 3 trials per participant

# A test chapter for softlab reproduce (tests/reproduce): the fake engine method of tests/fakes_engine.py.
format: 1
chapter: 98
title: A test chapter
docs: docs/reproduce.md
protocols:
  a:
    file: fake_a.yaml
    quick: {phases.0.repetitions: 2}
  b:
    file: fake_b.yaml
  later:
    file: fake_not_built.yaml
results:
  - quantity: success over every cell of a
    source: Table 98.1
    thesis: 0.5
    protocol: a
    value: {path: [success, {}, successes], over: [success, {}, judged]}
    band: {abs: 0.6}
    docs: "#what-a-row-says"
  - quantity: mean draw of a
    source: §98.2
    thesis: 0.5
    protocol: a
    value: {path: [method, mean_draw, all]}
    band: {rel: 0.01}
    docs: "#what-a-row-says"
  - quantity: mean draw of b, fast cells
    source: §98.2
    thesis: 0.4
    protocol: b
    value: {path: [metrics, {cell~: speed=fast, metric: draw}, mean], reduce: mean}
    docs: "#what-a-row-says"
  - quantity: success of the chapter's later experiment
    source: §98.3
    thesis: 0.9
    thesis_text: 9/10
    protocol: later
    value: {path: [success, {}, rate], reduce: mean}
    band: {abs: 0.1}
    docs: "#what-a-row-says"
  - quantity: a number softlab does not compute
    source: §98.4
    thesis: 1
    protocol: b
    value: {path: [method, nothing]}
    band: {abs: 1}

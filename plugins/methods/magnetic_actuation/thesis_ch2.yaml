# The thesis's numbers of ch. 2 (magnetic actuation), for `softlab reproduce thesis`.
# Format: softlab.reproduce's docstring and docs/reproduce.md. A success is 1 (the thesis shows the
# motion happen) or 0; the moments and the U-core force are the thesis's own formulas (Eqs. 2.6 and
# §2.2.2) evaluated with its numbers, so softlab must match them closely.
format: 1
chapter: 2
title: Magnetic actuation for soft hands
docs: docs/ch2_magnetics.md
protocols:
  guidance:
    file: ch2_guidance.yaml
  noncontact:
    file: ch2_noncontact.yaml
  doa:
    file: ch2_doa.yaml
  design_sweep:
    file: ch2_design_sweep.yaml
    quick:
      variables.current.levels: [0.41]
      variables.turns.levels: [1200]
      variables.grade.levels: [N35, N52_thesis]
      variables.magnet.levels: ["10x5", "10x2"]
      method.options.samples: 8
results:
  - quantity: "electromagnet moment N i S (A·m²)"
    source: §2.2, Eq. 2.6
    thesis: 0.065436
    protocol: guidance
    value: {path: [metrics, {cell: "current=0.41,scenario=guidance", metric: moment_em}, mean]}
    band: {rel: 0.001}
    docs: "#the-physics-with-numbers"
  - quantity: "N52 cylinder 10 × 5 mm moment (A·m²)"
    source: §2.2.1
    thesis: 0.3125
    protocol: guidance
    value: {path: [metrics, {cell: "current=0.41,scenario=guidance", metric: moment_pm}, mean]}
    band: {rel: 0.001}
    docs: "#the-physics-with-numbers"
  - quantity: "guidance of the fingertip at 0.41 A reaches the target"
    source: §2.2.1, Fig. 2.2
    thesis: 1
    protocol: guidance
    value: {path: [success, {cell: "current=0.41,scenario=guidance"}, rate]}
    band: {abs: 0}
    docs: "#results-beside-the-thesis-untuned"
  - quantity: "mug handle hooked at 0.41 A"
    source: §2.2.1, Fig. 2.3
    thesis: 1
    protocol: guidance
    value: {path: [success, {cell: "current=0.41,scenario=mug_handle"}, rate]}
    band: {abs: 0}
    docs: "#results-beside-the-thesis-untuned"
  - quantity: "U-core pull on the comb at 8 cm (mN)"
    source: §2.2.2
    thesis: 1.1882289
    protocol: noncontact
    value: {path: [metrics, {cell: "force_model=ucore,gap_mm=80", metric: force_start_mN}, mean]}
    band: {rel: 0.01}
    docs: "#results-beside-the-thesis-untuned"
  - quantity: "comb lifted from 8 cm by the U-core"
    source: §2.2.2, Fig. 2.5
    thesis: 1
    thesis_text: '"exceeding the object''s weight"'
    protocol: noncontact
    value: {path: [success, {cell: "force_model=ucore,gap_mm=80"}, rate]}
    band: {abs: 0}
    docs: "#results-beside-the-thesis-untuned"
  - quantity: "gap at which the U-core's pull equals the comb's weight (mm)"
    source: §2.2.2 (its formula)
    thesis: 5.57
    protocol: noncontact
    value: {path: [metrics, {cell: "force_model=ucore,gap_mm=80", metric: lift_gap_mm}, mean]}
    band: {abs: 0.05}
    docs: "#results-beside-the-thesis-untuned"
  - quantity: "adduction of index and middle from a 2.8 cm gap, coil only"
    source: §2.3.1, Fig. 2.6
    thesis: 1
    protocol: doa
    value: {path: [success, {cell: "core_length_mm=0,scenario=adduction"}, rate]}
    band: {abs: 0}
    docs: "#results-beside-the-thesis-untuned"
  - quantity: "adduction from a 2.8 cm gap, 10 mm core"
    source: §2.3.1, Fig. 2.6
    thesis: 1
    protocol: doa
    value: {path: [success, {cell: "core_length_mm=10,scenario=adduction"}, rate]}
    band: {abs: 0}
    docs: "#results-beside-the-thesis-untuned"
  - quantity: "abduction: largest distance between the tips, 10 mm core (mm)"
    source: §2.3.1, Fig. 2.7
    thesis: 43
    protocol: doa
    value: {path: [metrics, {cell: "core_length_mm=10,scenario=abduction", metric: max_distance_mm}, mean]}
    band: {abs: 3}
    docs: "#results-beside-the-thesis-untuned"

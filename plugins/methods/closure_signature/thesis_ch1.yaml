# The thesis's numbers of ch. 1 (Closure Signature), for `softlab reproduce thesis`.
# Format: softlab.reproduce's docstring and docs/reproduce.md. The CSs are compared component by
# component in the wrist frame of each hand (facts.md: the raw trajectories are not published, so
# the bands are wide: they say "same direction", not "same number"). The tabletop experiments of
# §1.3 (Exps. 1-3) are listed here and picked up when their protocols exist.
format: 1
chapter: 1
title: Closure Signature grasping with soft hands
docs: docs/ch1_closure_signature.md
protocols:
  closures_rbo_hand2:
    file: ch1_closures_rbo_hand2.yaml
  closures_softhand:
    file: ch1_closures_softhand.yaml
  exp1_softhand:
    file: ch1_exp1_softhand.yaml
    quick: {phases.0.repetitions: 1}
  exp2_rbo_cs_vs_s:
    file: ch1_exp2_rbo_cs_vs_s.yaml
    quick: {phases.0.repetitions: 1}
  exp3_pinch_precision:
    file: ch1_exp3_pinch_precision.yaml
    quick: {phases.0.repetitions: 1}
  exp3_precision_iiwa:
    file: ch1_exp3_precision_iiwa.yaml
    quick: {phases.0.repetitions: 1}
results:
  - quantity: "RBO Hand 2 heavy wrap: v_CS x"
    source: §1.1.1
    thesis: 0.9164
    protocol: closures_rbo_hand2
    value: {path: [metrics, {cell: closure=heavy_wrap, metric: v_cs_x}, mean]}
    band: {abs: 0.2}
    docs: "#simulated-css-against-the-thesiss"
  - quantity: "RBO Hand 2 heavy wrap: angle between softlab's CS and the thesis's (°)"
    source: §1.1.1
    thesis: 0
    protocol: closures_rbo_hand2
    value: {path: [metrics, {cell: closure=heavy_wrap, metric: thesis_angle_deg}, mean]}
    band: {abs: 30}
    docs: "#simulated-css-against-the-thesiss"
  - quantity: "RBO Hand 2 heavy wrap: o_h x (mm)"
    source: §1.1.1
    thesis: 100
    protocol: closures_rbo_hand2
    value: {path: [metrics, {cell: closure=heavy_wrap, metric: o_h_x_mm}, mean]}
    band: {abs: 20}
    docs: "#simulated-css-against-the-thesiss"
  - quantity: "RBO Hand 2 lateral pinch: angle between softlab's CS and the thesis's (°)"
    source: §1.1.2
    thesis: 0
    protocol: closures_rbo_hand2
    value: {path: [metrics, {cell: closure=lateral_pinch, metric: thesis_angle_deg}, mean]}
    band: {abs: 30}
    docs: "#simulated-css-against-the-thesiss"
  - quantity: "SoftHand precision: angle between softlab's CS and the thesis's (°)"
    source: §1.1.2
    thesis: 0
    protocol: closures_softhand
    value: {path: [metrics, {cell: closure=precision, metric: thesis_angle_deg}, mean]}
    band: {abs: 30}
    docs: "#simulated-css-against-the-thesiss"
  - quantity: "SoftHand precision: o_h x (mm)"
    source: §1.1.2
    thesis: 98
    protocol: closures_softhand
    value: {path: [metrics, {cell: closure=precision, metric: o_h_x_mm}, mean]}
    band: {abs: 20}
    docs: "#simulated-css-against-the-thesiss"
  - quantity: "Exp. 1, Pisa/IIT SoftHand: successful grasps over all objects"
    source: §1.3.2
    thesis: 0.8818
    thesis_text: 97/110
    protocol: exp1_softhand
    value: {path: [success, {}, successes], over: [success, {}, judged]}
    band: {abs: 0.1}
    docs: "#cs-alignment-and-s-alignment-123-133-142"
  - quantity: "Exp. 2, RBO Hand 2: success with CS-alignment"
    source: §1.3.3
    thesis: 0.9
    thesis_text: 90 %
    protocol: exp2_rbo_cs_vs_s
    value: {path: [success, {cell~: alignment=cs}, successes], over: [success, {cell~: alignment=cs}, judged]}
    band: {abs: 0.15}
    docs: "#cs-alignment-and-s-alignment-123-133-142"
  - quantity: "Exp. 2, RBO Hand 2: success with S-alignment"
    source: §1.3.3
    thesis: 0.425
    thesis_text: 42.5 %
    protocol: exp2_rbo_cs_vs_s
    value: {path: [success, {cell~: alignment=s}, successes], over: [success, {cell~: alignment=s}, judged]}
    band: {abs: 0.15}
    docs: "#cs-alignment-and-s-alignment-123-133-142"
  - quantity: "Exp. 3, lateral pinch: strawberry"
    source: §1.3.4.1
    thesis: 1.0
    thesis_text: 5/5
    protocol: exp3_pinch_precision
    value: {path: [success, {cell~: "closure=lateral_pinch,object=strawberry"}, successes],
            over: [success, {cell~: "closure=lateral_pinch,object=strawberry"}, judged]}
    band: {abs: 0.2}
    docs: "#cs-alignment-and-s-alignment-123-133-142"
  - quantity: "Exp. 3, lateral pinch: Lego Duplo"
    source: §1.3.4.1
    thesis: 1.0
    thesis_text: 5/5
    protocol: exp3_pinch_precision
    value: {path: [success, {cell~: "closure=lateral_pinch,object=lego_duplo"}, successes],
            over: [success, {cell~: "closure=lateral_pinch,object=lego_duplo"}, judged]}
    band: {abs: 0.2}
    docs: "#cs-alignment-and-s-alignment-123-133-142"
  - quantity: "Exp. 3, lateral pinch: small cube"
    source: §1.3.4.1
    thesis: 0.0
    thesis_text: 0/5
    protocol: exp3_pinch_precision
    value: {path: [success, {cell~: "closure=lateral_pinch,object=small_cube"}, successes],
            over: [success, {cell~: "closure=lateral_pinch,object=small_cube"}, judged]}
    band: {abs: 0.2}
    docs: "#cs-alignment-and-s-alignment-123-133-142"
  - quantity: "Exp. 3, precision: small cube"
    source: §1.3.4.2
    thesis: 0.7
    thesis_text: 7/10
    protocol: exp3_precision_iiwa
    value: {path: [success, {cell~: "closure=precision,object=small_cube"}, successes],
            over: [success, {cell~: "closure=precision,object=small_cube"}, judged]}
    band: {abs: 0.2}
    docs: "#cs-alignment-and-s-alignment-123-133-142"
  - quantity: "Exp. 3, precision: small vial"
    source: §1.3.4.2
    thesis: 0.8
    thesis_text: 8/10
    protocol: exp3_precision_iiwa
    value: {path: [success, {cell~: "closure=precision,object=small_vial"}, successes],
            over: [success, {cell~: "closure=precision,object=small_vial"}, judged]}
    band: {abs: 0.2}
    docs: "#cs-alignment-and-s-alignment-123-133-142"

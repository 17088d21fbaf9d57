# The thesis's numbers of ch. 5 (the FingerPen study, §5.4), for `softlab reproduce thesis`.
# Format: softlab.reproduce's docstring and docs/reproduce.md. Differences are FingerPen − FreeFinger
# (CSS px, paired over the participants); questionnaire answers are percentages of participants.
# The virtual participants' model is an assumption (docs/ch5_fingerpen_study.md): wide bands.
format: 1
chapter: 5
title: The FingerPen handwriting study
docs: docs/ch5_fingerpen_study.md
protocols:
  exp1_workspace:
    file: ch5_exp1_workspace.yaml
    quick: {participants.count: 6}
  exp2_precision:
    file: ch5_exp2_precision.yaml
    quick: {participants.count: 4, phases.0.repetitions: 1, phases.1.repetitions: 1, phases.2.repetitions: 1}
  pen_comparison:
    file: ch5_pen_comparison.yaml
    quick: {participants.ids: [S01, S02, S03], phases.2.repetitions: 1}
results:
  - {quantity: "Exp. 1: workspace width, FingerPen − FreeFinger (px)", source: "§5.4.1", thesis: -17.1,
     protocol: exp1_workspace, value: {path: [method, "posture comparison (FingerPen − FreeFinger, paired)", {metric: width}, diff]}, band: {abs: 10}, docs: "#the-virtual-study-beside-the-thesis"}
  - {quantity: "Exp. 1: workspace height, FingerPen − FreeFinger (px)", source: "§5.4.1", thesis: -10.3,
     protocol: exp1_workspace, value: {path: [method, "posture comparison (FingerPen − FreeFinger, paired)", {metric: height}, diff]}, band: {abs: 10}, docs: "#the-virtual-study-beside-the-thesis"}
  - {quantity: "Exp. 1: participants with a smaller workspace with the FingerPen (%)", source: "§5.4.1, Fig. 5.4c", thesis: 72,
     protocol: exp1_workspace, value: {path: [method, "workspace reduction (Fig. 5.4c)", 0, reduced_percent]},
     band: {abs: 15}, docs: "#the-virtual-study-beside-the-thesis"}
  - {quantity: "FP1 difficult to keep the posture: at the beginning (%)", source: "§5.4.3", thesis: 48,
     protocol: exp2_precision, value: {path: [questionnaires, {item: FP1}, percent, "at the beginning"]},
     band: {abs: 20}, docs: "#the-virtual-study-beside-the-thesis"}
  - {quantity: "FP1: no (%)", source: "§5.4.3", thesis: 48,
     protocol: exp2_precision, value: {path: [questionnaires, {item: FP1}, percent, "no"]},
     band: {abs: 20}, docs: "#the-virtual-study-beside-the-thesis"}
  - {quantity: "FP3 training very useful (%)", source: "§5.4.3", thesis: 28,
     protocol: exp2_precision, value: {path: [questionnaires, {item: FP3}, percent, "very useful"]},
     band: {abs: 20}, docs: "#the-virtual-study-beside-the-thesis"}
  - {quantity: "FP4 posture natural (%)", source: "§5.4.3", thesis: 56,
     protocol: exp2_precision, value: {path: [questionnaires, {item: FP4}, percent, natural]},
     band: {abs: 20}, docs: "#the-virtual-study-beside-the-thesis"}

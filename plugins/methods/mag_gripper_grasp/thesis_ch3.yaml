# The thesis's numbers of ch. 3 (the Mag-Gripper), for `softlab reproduce thesis`.
# Format: softlab.reproduce's docstring and docs/reproduce.md. Successes are rates (8/10 = 0.8);
# attraction distances and mark spreads come from the method's tables in `softlab show` (mm, mean over the trials
# that sensed the plate rise).
format: 1
chapter: 3
title: The Mag-Gripper for garments
docs: docs/ch3_mag_gripper.md
protocols:
  plate_size:
    file: ch3_plate_size.yaml
    quick: {phases.0.repetitions: 1}
  garments:
    file: ch3_garments.yaml
    quick: {phases.0.repetitions: 1}
  uncertainty:
    file: ch3_uncertainty.yaml
    quick: {phases.0.repetitions: 1, phases.1.repetitions: 1}
  magnet_on_off:
    file: ch3_magnet_on_off.yaml
    quick: {phases.0.repetitions: 1}
results:
  - {quantity: "plate 1.0 cm: successful grasps", source: "§3.3.1, Table 3.1", thesis: 0.8, thesis_text: 8/10,
     protocol: plate_size, value: {path: [success, {cell: plate_side_mm=10}, rate]}, band: {abs: 0.2},
     docs: "#experiments"}
  - {quantity: "plate 1.8 cm: successful grasps", source: "§3.3.1, Table 3.1", thesis: 0.9, thesis_text: 9/10,
     protocol: plate_size, value: {path: [success, {cell: plate_side_mm=18}, rate]}, band: {abs: 0.2},
     docs: "#experiments"}
  - {quantity: "plate 2.5 cm: successful grasps", source: "§3.3.1, Table 3.1", thesis: 0.9, thesis_text: 9/10,
     protocol: plate_size, value: {path: [success, {cell: plate_side_mm=25}, rate]}, band: {abs: 0.2},
     docs: "#experiments"}
  - {quantity: "T-shirt: successful grasps", source: "§3.3.2, Table 3.2", thesis: 1.0, thesis_text: 5/5,
     protocol: garments, value: {path: [success, {cell: garment=tshirt}, rate]}, band: {abs: 0.2},
     docs: "#experiments"}
  - {quantity: "pullover: successful grasps", source: "§3.3.2, Table 3.2", thesis: 1.0, thesis_text: 5/5,
     protocol: garments, value: {path: [success, {cell: garment=pullover}, rate]}, band: {abs: 0.2},
     docs: "#experiments"}
  - {quantity: "bib: successful grasps", source: "§3.3.2, Table 3.2", thesis: 1.0, thesis_text: 5/5,
     protocol: garments, value: {path: [success, {cell: garment=bib}, rate]}, band: {abs: 0.2},
     docs: "#experiments"}
  - {quantity: "towel: successful grasps", source: "§3.3.2, Table 3.2", thesis: 0.8, thesis_text: 4/5,
     protocol: garments, value: {path: [success, {cell: garment=towel}, rate]}, band: {abs: 0.2},
     docs: "#experiments"}
  - {quantity: "T-shirt: attraction distance (mm)", source: "§3.3.2, Table 3.2", thesis: 6,
     protocol: garments, value: {path: [method, "Table 3.2*", {garment: tshirt}, "attraction distance (mm, mean)"]},
     band: {abs: 3}, docs: "#experiments"}
  - {quantity: "pullover: attraction distance (mm)", source: "§3.3.2, Table 3.2", thesis: 5,
     protocol: garments, value: {path: [method, "Table 3.2*", {garment: pullover}, "attraction distance (mm, mean)"]},
     band: {abs: 3}, docs: "#experiments"}
  - {quantity: "bib: attraction distance (mm)", source: "§3.3.2, Table 3.2", thesis: 3,
     protocol: garments, value: {path: [method, "Table 3.2*", {garment: bib}, "attraction distance (mm, mean)"]},
     band: {abs: 3}, docs: "#experiments"}
  - {quantity: "towel: attraction distance (mm)", source: "§3.3.2, Table 3.2", thesis: 2,
     protocol: garments, value: {path: [method, "Table 3.2*", {garment: towel}, "attraction distance (mm, mean)"]},
     band: {abs: 3}, docs: "#experiments"}
  - {quantity: "estimate 1 cm off along x, no blind grasp: plates sensed on the first descent (of 10; of 1 with --quick)",
     source: "§3.3.4", thesis: 7, thesis_text: 7/10 attracted, protocol: uncertainty,
     value: {path: [method, "§3.3.4*", {blind_grasp: "off", error_x_mm: 10}, "sensed on the first descent"]},
     band: {abs: 2}, docs: "#experiments",
     note: "the thesis counts attracted plates; softlab the contacts sensed on the first descent"}
  - {quantity: "with the magnet: jaw marks from the target (mm)", source: "§3.3.3", thesis: 50, thesis_text: ~5 cm,
     protocol: magnet_on_off,
     value: {path: [method, "§3.3.3*", {magnet: "on"}, "jaw-mark distance (mm, mean)"]},
     band: {abs: 20}, docs: "#experiments"}
  - {quantity: "without the magnet: jaw marks from the target (mm)", source: "§3.3.3", thesis: 100, thesis_text: ~10 cm,
     protocol: magnet_on_off,
     value: {path: [method, "§3.3.3*", {magnet: "off"}, "jaw-mark distance (mm, mean)"]},
     band: {abs: 30}, docs: "#experiments"}
  - {quantity: "plate 1.0 cm: spread of the jaw marks (mm)", source: "§3.3.1, Table 3.1", thesis: 15.1,
     protocol: plate_size, value: {path: [method, "Table 3.1*", {plate_side_mm: 10}, "mark spread (mm)"]},
     band: {abs: 8}, docs: "#experiments",
     note: "the thesis's radius of the circle holding every mark; softlab's spread of the marks"}
  - {quantity: "plate 1.8 cm: spread of the jaw marks (mm)", source: "§3.3.1, Table 3.1", thesis: 21.2,
     protocol: plate_size, value: {path: [method, "Table 3.1*", {plate_side_mm: 18}, "mark spread (mm)"]},
     band: {abs: 8}, docs: "#experiments",
     note: "the thesis's radius of the circle holding every mark; softlab's spread of the marks"}
  - {quantity: "plate 2.5 cm: spread of the jaw marks (mm)", source: "§3.3.1, Table 3.1", thesis: 24.5,
     protocol: plate_size, value: {path: [method, "Table 3.1*", {plate_side_mm: 25}, "mark spread (mm)"]},
     band: {abs: 8}, docs: "#experiments",
     note: "the thesis's radius of the circle holding every mark; softlab's spread of the marks"}

"""The common small objects of thesis §3.3.5 as the ``mag_gripper_table`` world models them.

§3.3.5: "two small boxes, a comb, hair barrettes and paper clips". The 1 cm
square plate of §3.3.1 sat on the top of the boxes and on the comb's handle;
the barrettes and the paper clips were ferromagnetic already (in one
barrette "the magnetic element consisted in a spring 5 mm long", §3.4.5).
The heaviest object, a box, weighed 25 g; the sizes spanned "0.1 cm x 4.5 cm
(paper clip)" to "4.5 cm x 6.5 cm (box)"; 12 attempts, all successful.

Each object is one rigid body (a box, the world's ``plate`` body) lying on
the table, its long side along y (across the jaws' travel, which is x). The
magnet pulls its ferromagnetic part with the U-core law of §2.2.2, the gap
area ``A_g`` being the smaller of the pole face and the ferromagnetic area
facing it (``iron_area``); the jaws then pinch the body itself. What the
thesis does not give is chosen here, not fitted (docs/ch3_mag_gripper.md):

- box: 45 × 65 mm and 25 g (the thesis's heaviest and largest), 20 mm tall
  (not given); the 1 cm plate (1 cm²) on its top. Only one of the two boxes
  is given, so one box is modelled;
- comb: a pocket comb 25 × 100 × 4 mm, 8 g (not given: lighter than the
  box, as the thesis says); the 1 cm plate on its handle, over its centre;
- barrette: 10 × 55 × 4 mm, 3 g (not given); steel only in a 5 × 2 mm
  spring at its centre (§3.4.5's spring): 0.1 cm² of iron facing the pole;
- paper clip: 8 × 45 × 1 mm (the thesis's 0.1 cm × 4.5 cm: 1 mm wire, 45 mm
  long; 8 mm wide, a jumbo clip), all steel: about 150 mm of 1 mm wire,
  0.9 g; under the 20 mm pole face lie three runs of wire, 3 × 1 × 20 mm =
  0.6 cm² of iron.
"""

from __future__ import annotations

from typing import NamedTuple


class SmallObject(NamedTuple):
    """One §3.3.5 object: full size (m; x across the jaws, y along them, z up), mass (kg), iron area (m²)."""

    size: tuple[float, float, float]
    mass: float
    iron_area: float
    what: str


OBJECTS: dict[str, SmallObject] = {
    "box": SmallObject((0.045, 0.065, 0.020), 0.025, 1.0e-4, "small box, the 1 cm plate on its top"),
    "comb": SmallObject((0.025, 0.100, 0.004), 0.008, 1.0e-4, "pocket comb, the 1 cm plate on its handle"),
    "barrette": SmallObject((0.010, 0.055, 0.004), 0.003, 0.1e-4, "hair barrette, a 5 mm steel spring"),
    "paper_clip": SmallObject((0.008, 0.045, 0.001), 0.0009, 0.6e-4, "jumbo paper clip, 1 mm steel wire"),
}

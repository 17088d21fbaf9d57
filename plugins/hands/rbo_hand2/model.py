"""The RBO Hand 2 as a lumped-parameter MuJoCo model: 7 PneuFlex actuators, 5 fingers + 2 palm actuators.

The RBO Hand 2 has no public kinematic model; this one is softlab's own,
built from the thesis's description (§1.1.1, §1.4.2–1.4.3: 7 pneumatic
actuators, fingers that close "by depicting a sort of self-rolling spiral",
"with a certain velocity and with some delays between each other") and the
published operating range (~10–80 kPa). Every number below is an assumption,
chosen for a hand of the RBO Hand 2's size, not tuned to the thesis's CS:

- A PneuFlex finger is a chain of ``SEGMENTS`` rigid segments joined by
  compliant hinges that bend in one plane (the passive wires keep it there).
  Pressure p puts the torque c·p on every hinge (c = chamber area × lever
  arm, 7.5e-7 m³: 1.5 cm² × 5 mm); hinge i has stiffness k_i. In free space
  q_i = c p / k_i. The stiffness falls from the base to the tip (×1.4 … ×0.8),
  so the tip curls more than the base: the spiral.
- A finger's chamber pressure follows the commanded pressure through a dead
  time (the valve sequence: thumb 0, index 0.05, middle 0.10, ring 0.15,
  little 0.20 s) and a first-order lag (0.15 s, hose and chamber filling).
  The dead time is applied by the controller; the lag is MuJoCo's actuator
  filter.
- The thumb's rest direction is 35° from x in the palm plane, rolled −50° about
  itself so that it bends towards the palm's centre. Palm actuator 1 rotates the thumb's mount towards the palm (opposition,
  ~70° at full pressure); palm actuator 2 folds the plate carrying the ring
  and little fingers towards the palm (~30°).
- Full closure is 80 kPa on the fingers, 60 kPa on the palm actuators.
  Segments are silicone capsules (1100 kg/m³, radius 9 mm); no gravity.

Frame: the thesis's wrist frame of a right hand — x towards the middle
finger, y towards the thumb, z out of the back of the hand.
"""

from __future__ import annotations

import math

from softlab_plugins.methods.closure_signature.mjcf import el, to_xml

SEGMENTS = 6
LEVER = 7.5e-7  # m³: torque per pascal on each hinge
P_FINGER = 80e3  # Pa at closure 1
P_PALM = 60e3
GRADING = (1.4, 1.25, 1.1, 1.0, 0.9, 0.8)  # stiffness multipliers, base to tip
K_FINGER = LEVER * P_FINGER / (1.5 * math.pi / SEGMENTS)  # mean hinge bends 270°/6 at 80 kPa
K_THUMB_MOUNT = LEVER * P_PALM / math.radians(70)
K_ULNAR = LEVER * P_PALM / math.radians(30)
LAG = 0.15  # s
DELAYS = {"thumb": 0.0, "index": 0.05, "middle": 0.10, "ring": 0.15, "little": 0.20, "palm_thumb": 0.0, "palm_ulnar": 0.0}
RADIUS = 0.009

FINGERS = {  # base in the parent's frame (m), length (m), parent
    "index": ((0.075, 0.030, 0.0), 0.090, "palm"),
    "middle": ((0.078, 0.010, 0.0), 0.095, "palm"),
    "ring": ((0.075, -0.010, 0.0), 0.090, "ulnar"),
    "little": ((0.068, -0.030, 0.0), 0.080, "ulnar"),
}
THUMB_MOUNT = (0.025, 0.045, -0.010)
THUMB_LENGTH = 0.075
THUMB_REST = math.radians(35)
THUMB_ROLL = math.radians(-50)
ACTUATORS = ("thumb", "index", "middle", "ring", "little", "palm_thumb", "palm_ulnar")

CLOSURES = {
    "heavy_wrap": {
        "kind": "power",
        "points": ["thumb_tip", "index_tip", "middle_tip", "ring_tip", "little_tip", "palm_thumb", "palm_ulnar"],
        "actuators": list(ACTUATORS), "from": 0.0, "to": 1.0,
    },
    "lateral_pinch": {
        "kind": "pinch",
        "points": ["palm_thumb", "palm_ulnar", "thumb_tip", "index_tip"],
        "actuators": ["thumb", "index", "palm_thumb", "palm_ulnar"], "from": 0.0, "to": 1.0,
    },
}


def _qmul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)


def _collide(bit: int) -> dict:
    return {"contype": 1 << bit, "conaffinity": 0xFF & ~(1 << bit)}


def _finger_chain(name: str, length: float, bit: int) -> list:
    """Nested segment bodies: segment 0's joint sits in the finger's root body."""
    seg = length / SEGMENTS
    col = _collide(bit)
    child: list = [el("site", name=f"{name}_tip", pos=(seg, 0, 0), size=0.003)]
    for i in reversed(range(SEGMENTS)):
        content = [
            el("joint", name=f"{name}_j{i}", axis=(0, 1, 0), range=(0.0, 1.4),
               stiffness=K_FINGER * GRADING[i], damping=0.002),
            el("geom", name=f"{name}_s{i}", type="capsule", fromto=(0, 0, 0, seg, 0, 0), size=RADIUS, **col),
            *child,
        ]
        child = [el("body", content, name=f"{name}_seg{i}", pos=(seg, 0, 0) if i > 0 else (0, 0, 0))]
    return child


def mjcf() -> str:
    """The MJCF text of the (right) RBO Hand 2 model."""
    palm_col = {"contype": 1 << 5, "conaffinity": 0x1F}
    fingers_palm, fingers_ulnar = [], []
    for bit, (name, (pos, length, parent)) in enumerate(FINGERS.items(), start=1):
        body = el("body", _finger_chain(name, length, bit), name=f"{name}_base", pos=pos)
        (fingers_palm if parent == "palm" else fingers_ulnar).append(body)
    # thumb base: rest direction THUMB_REST from x in the palm plane, rolled about itself by
    # THUMB_ROLL so that it bends towards the palm's centre (medial and palmar), not straight down
    qz = (math.cos(THUMB_REST / 2), 0.0, 0.0, math.sin(THUMB_REST / 2))
    qx = (math.cos(THUMB_ROLL / 2), math.sin(THUMB_ROLL / 2), 0.0, 0.0)
    quat = _qmul(qz, qx)
    thumb = el("body", [
        el("joint", name="palm_thumb_j", axis=(-1, 0, 0), range=(0.0, math.radians(95)), stiffness=K_THUMB_MOUNT, damping=0.004),
        el("geom", name="thumb_mount", type="box", pos=(0.004, 0.0, 0), size=(0.010, 0.003, 0.008), **palm_col),
        el("site", name="palm_thumb", pos=(0.004, 0.0, -0.008), size=0.004),
        el("body", _finger_chain("thumb", THUMB_LENGTH, 0), name="thumb_base", pos=(0.016, 0.014, 0),
           quat=quat),
    ], name="thumb_mount_body", pos=THUMB_MOUNT)
    ulnar = el("body", [
        el("joint", name="palm_ulnar_j", axis=(1, 0, 0), range=(0.0, math.radians(45)), stiffness=K_ULNAR, damping=0.004),
        el("geom", name="ulnar_plate", type="box", pos=(0.040, -0.022, 0), size=(0.017, 0.021, 0.008), **palm_col),
        el("site", name="palm_ulnar", pos=(0.040, -0.022, -0.008), size=0.004),
        *fingers_ulnar,
    ], name="ulnar_plate_body", pos=(0.0, -0.001, 0.0))
    palm = [
        el("geom", name="palm", type="box", pos=(0.032, 0.020, 0), size=(0.032, 0.020, 0.008), **palm_col),
        el("geom", name="wrist_plate", type="box", pos=(0.012, -0.022, 0), size=(0.012, 0.021, 0.008), **palm_col),
        el("site", name="wrist", pos=(0, 0, 0), size=0.004),
        *fingers_palm, thumb, ulnar,
    ]
    tendons, actuators = [], []
    for name in ACTUATORS:
        if name.startswith("palm_"):
            joints = [el("joint", joint=f"{name}_j", coef=1.0)]
            pmax = P_PALM
        else:
            joints = [el("joint", joint=f"{name}_j{i}", coef=1.0) for i in range(SEGMENTS)]
            pmax = P_FINGER
        tendons.append(el("fixed", joints, name=f"{name}_chamber"))
        # input: closure in [0, 1]; force = pressure × LEVER on every hinge of the chamber
        actuators.append(el("general", name=name, tendon=f"{name}_chamber", dyntype="filter", dynprm=LAG,
                            gainprm=pmax * LEVER, ctrlrange=(0.0, 1.0), ctrllimited="true"))
    root = el("mujoco", [
        "RBO Hand 2 lumped-parameter model, generated by softlab_plugins.hands.rbo_hand2.model",
        el("compiler", angle="radian", autolimits="true", boundmass=1e-4, boundinertia=1e-9),
        el("option", timestep=0.001, gravity=(0, 0, 0), integrator="implicitfast"),
        el("default", [
            el("joint", type="hinge", springref=0.0, armature=1e-6, limited="true"),
            el("geom", density=1100.0, friction=(0.9, 0.005, 0.0001), solref=(0.005, 1.0)),
        ]),
        el("worldbody", [el("body", palm, name="palm_body", pos=(0, 0, 0))]),
        el("tendon", tendons),
        el("actuator", actuators),
    ], model="rbo_hand2")
    return to_xml(root)


def write_models(directory) -> list:
    from pathlib import Path

    p = Path(directory) / "rbo_hand2.xml"
    p.write_text(mjcf(), encoding="utf-8")
    return [p]

"""The Pisa/IIT SoftHand as a MuJoCo model: 19 joints, one synergy, an adaptive tendon transmission.

Published numbers (the CentroEPiaggio pisa-iit-soft-hand URDF, as gathered in
the project's reference facts): 19 joints — per finger abduction, inner,
middle, outer flexion; thumb abduction, inner, outer — synergy weights (thumb
abd 1.3, inner 1.3, outer 1.0; index abd −0.2, middle 0, ring 0.2, little
0.4; flexions 1.0), limits (abd ±30°, thumb abd 0–90°, flexion 0–45° per
joint of a rolling pair) and the finger bases. Each flexion is a rolling
joint: two hinges of 0–45° each, a short link apart.

The adaptive synergy τ_q = Rᵀ τ_m − E q is MuJoCo's fixed tendon: the tendon
length is Σ w_i q_i, the one motor pulls it with force τ_m, each joint gets
w_i τ_m, and every hinge has a spring of stiffness E (0.5 N·m/rad). In free
space the equilibrium is q = E⁻¹ R τ_m; τ_m = σ E π/4 so that σ = 1 brings a
free flexion hinge exactly to its 45° limit. Where a phalanx meets the palm
or another finger, the contact stops it and the others keep closing — the
adaptivity of the real hand.

Assumptions (not in the published numbers; written in
docs/ch1_closure_signature.md): phalanx lengths of a human-sized hand,
capsule radii, the rolling-link length (6 mm), abduction axes along the palm
normal with the weights' signs closing the fingers together, the thumb's rest
direction (60° from the middle finger, in the palm plane) and its
abduction axis (the wrist frame's x), a 0.05 s first-order motor lag, no
gravity (the closure is a property of the hand, not of its pose).

Frame: the thesis's wrist frame — x towards the middle finger, z out of the
back of the hand, y = z × x (towards the thumb of a right hand, away from the
thumb of a left hand). Published bases are in the URDF frame (z distal, y
thumb-wards, x palmar) and are mapped as (x, y, z)_wrist = (z, y, −x)_URDF;
the left hand is the mirror image in y.
"""

from __future__ import annotations

import math

from softlab_plugins.methods.closure_signature.mjcf import el, to_xml

STIFFNESS = 0.5  # N·m/rad per hinge (E)
TAU_MAX = STIFFNESS * math.pi / 4  # N·m, motor torque at σ = 1
ROLL_LINK = 0.006  # m between the two hinges of a rolling joint
FLEX_MAX = math.pi / 4  # per hinge of a pair
ABD_MAX = math.radians(30)

#: URDF-frame finger bases (mm), right hand
BASES_URDF_MM = {
    "index": (-3.3, 19.5, 93.7),
    "middle": (-3.3, 0.0, 100.7),
    "ring": (-3.3, -19.5, 93.7),
    "little": (-3.3, -39.0, 83.7),
    "thumb": (5.67, 29.6, 55.3),
}
#: synergy weights (the URDF's mimic multipliers)
WEIGHTS = {
    "thumb_abd": 1.3, "thumb_inner": 1.3, "thumb_outer": 1.0,
    "index_abd": -0.2, "middle_abd": 0.0, "ring_abd": 0.2, "little_abd": 0.4,
}
#: assumed phalanx lengths (m): proximal, middle, distal (thumb: proximal, distal)
PHALANGES = {
    "index": (0.035, 0.022, 0.020),
    "middle": (0.038, 0.025, 0.022),
    "ring": (0.035, 0.022, 0.020),
    "little": (0.028, 0.018, 0.017),
    "thumb": (0.040, 0.030),
}
RADIUS = 0.0075
THUMB_REST = math.radians(60)  # rest direction of the thumb from x, in the palm plane
FINGERS = ("index", "middle", "ring", "little")

#: the 19 joints of the published model; every flexion is a rolling pair (hinges _a and _b)
JOINTS = [f"{f}_{j}" for f in FINGERS for j in ("abd", "inner", "middle", "outer")] + [
    "thumb_abd", "thumb_inner", "thumb_outer"
]

#: reference points (MJCF sites) of the closures
CLOSURES = {
    "heavy_wrap": {
        "kind": "power",
        "points": ["thumb_tip", "index_tip", "middle_tip", "ring_tip", "little_tip", "index_middle", "little_middle"],
        "from": 0.0, "to": 1.0,
    },
    "precision": {
        "kind": "precision",
        "points": ["thumb_tip", "thumb_proximal", "index_tip", "index_middle"],
        "from": 0.5, "to": 1.0,
    },
}


def base_wrist(name: str, side: str) -> tuple[float, float, float]:
    x, y, z = BASES_URDF_MM[name]
    s = 1.0 if side == "right" else -1.0
    return (z / 1000.0, s * y / 1000.0, -x / 1000.0)


def _axis(a: tuple[float, float, float], side: str) -> tuple[float, float, float]:
    """Hinge axis of the mirrored hand: a reflection S maps rotation (a, q) to (−S a, q)."""
    if side == "right":
        return a
    return (-a[0], a[1], -a[2])


def _collide(bit: int) -> dict:
    # a finger collides with the palm and the other fingers, never with itself
    return {"contype": 1 << bit, "conaffinity": 0b111111 & ~(1 << bit)}


def _rolling(prefix: str, length: float, side: str, col: dict, child: list, site: str | None, axis_local) -> list:
    """A rolling joint (two hinges ROLL_LINK apart) followed by a phalanx of ``length`` along local x."""
    ax = _axis(axis_local, side)
    phalanx = [
        el("joint", name=f"{prefix}_b", axis=ax, range=(0.0, FLEX_MAX)),
        el("geom", name=f"{prefix}_phalanx", type="capsule", fromto=(0.0, 0, 0, length, 0, 0), size=RADIUS, **col),
    ]
    if site:
        phalanx.append(el("site", name=site, pos=(length / 2, 0, 0), size=0.003))
    phalanx += child
    return [
        el("joint", name=f"{prefix}_a", axis=ax, range=(0.0, FLEX_MAX)),
        el("body", [*phalanx], name=f"{prefix}_link_b", pos=(ROLL_LINK, 0, 0)),
    ]


def _finger(name: str, bit: int, side: str) -> list:
    col = _collide(bit)
    p, m, d = PHALANGES[name]
    flex = (0.0, 1.0, 0.0)  # about +y a finger along +x curls towards −z (palmar)
    tip = [el("site", name=f"{name}_tip", pos=(d, 0, 0), size=0.003)]
    distal = el("body", _rolling(f"{name}_outer", d, side, col, tip, None, flex), name=f"{name}_middle_phalanx_end", pos=(m, 0, 0))
    middle = el("body", _rolling(f"{name}_middle", m, side, col, [distal], f"{name}_middle", flex), name=f"{name}_proximal_end", pos=(p, 0, 0))
    knuckle = [
        el("joint", name=f"{name}_abd", axis=_axis((0.0, 0.0, 1.0), side), range=(-ABD_MAX, ABD_MAX)),
        el("body", _rolling(f"{name}_inner", p, side, col, [middle], f"{name}_proximal", flex), name=f"{name}_inner_link", pos=(0, 0, 0)),
    ]
    return [el("body", knuckle, name=f"{name}_knuckle", pos=base_wrist(name, side))]


def _thumb(side: str) -> list:
    col = _collide(4)
    p, d = PHALANGES["thumb"]
    s = 1.0 if side == "right" else -1.0
    c, sn = math.cos(THUMB_REST), math.sin(THUMB_REST)
    # thumb body frame: local x along the rest direction, local z the palm normal
    quat_z = (math.cos(s * THUMB_REST / 2), 0.0, 0.0, math.sin(s * THUMB_REST / 2))
    flex = (0.0, 1.0, 0.0)  # curls the thumb palmar of its own plane: after abduction, across under the palm
    tip = [el("site", name="thumb_tip", pos=(d, 0, 0), size=0.003)]
    distal = el("body", _rolling("thumb_outer", d, side, col, tip, "thumb_distal", flex), name="thumb_proximal_end", pos=(p, 0, 0))
    inner = el("body", _rolling("thumb_inner", p, side, col, [distal], "thumb_proximal", flex), name="thumb_metacarpal", pos=(0, 0, 0), quat=quat_z)
    del c, sn
    base = [
        el("joint", name="thumb_abd", axis=_axis((-1.0, 0.0, 0.0), side), range=(0.0, math.pi / 2)),
        inner,
    ]
    return [el("body", base, name="thumb_base", pos=base_wrist("thumb", side))]


def _tendon(side: str) -> list:
    refs = []
    for f in FINGERS + ("thumb",):
        joints = ["abd", "inner", "outer"] if f == "thumb" else ["abd", "inner", "middle", "outer"]
        for j in joints:
            w = WEIGHTS.get(f"{f}_{j}", 1.0)
            if w == 0.0:
                continue
            if j == "abd":
                refs.append(el("joint", joint=f"{f}_abd", coef=w))
            else:
                refs += [el("joint", joint=f"{f}_{j}_a", coef=w), el("joint", joint=f"{f}_{j}_b", coef=w)]
    return [el("fixed", refs, name="synergy")]


def mjcf(side: str = "right") -> str:
    """The MJCF text of the right or left SoftHand."""
    if side not in ("right", "left"):
        raise ValueError(side)
    s = 1.0 if side == "right" else -1.0
    palm = [
        el("geom", name="palm", type="box", pos=(0.036, s * -0.0155, -0.002), size=(0.036, 0.0315, 0.010),
           contype=1 << 5, conaffinity=0b011111),
        el("site", name="palm_center", pos=(0.045, 0.0, -0.012), size=0.004),
        el("site", name="wrist", pos=(0.0, 0.0, 0.0), size=0.004),
    ]
    for i, f in enumerate(FINGERS):
        palm += _finger(f, i, side)
    palm += _thumb(side)
    root = el("mujoco", [
        f"Pisa/IIT SoftHand ({side}), generated by softlab_plugins.hands.pisa_iit_softhand.model",
        el("compiler", angle="radian", autolimits="true", boundmass=1e-4, boundinertia=1e-9),
        el("option", timestep=0.001, gravity=(0, 0, 0), integrator="implicitfast"),
        el("default", [
            el("joint", type="hinge", stiffness=STIFFNESS, springref=0.0, damping=0.01, armature=1e-5, limited="true",
               solreflimit=(0.004, 1.0)),
            el("geom", density=1100.0, friction=(0.8, 0.005, 0.0001), solref=(0.005, 1.0)),
        ]),
        el("worldbody", [el("body", palm, name="palm_body", pos=(0, 0, 0))]),
        el("tendon", _tendon(side)),
        el("actuator", [
            el("general", name="synergy_motor", tendon="synergy", dyntype="filter", dynprm=0.05,
               gainprm=TAU_MAX, ctrlrange=(0.0, 1.0), ctrllimited="true"),
        ]),
    ], model=f"pisa_iit_softhand_{side}")
    return to_xml(root)


def write_models(directory) -> list:
    """Write both sides' MJCF files into ``directory``; returns the paths."""
    from pathlib import Path

    out = []
    for side in ("right", "left"):
        p = Path(directory) / f"pisa_iit_softhand_{side}.xml"
        p.write_text(mjcf(side), encoding="utf-8")
        out.append(p)
    return out

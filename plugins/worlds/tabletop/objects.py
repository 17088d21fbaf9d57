"""The objects of thesis Table 1.1 as MuJoCo primitives: sizes (m), masses (kg) and how each is approximated.

Each :class:`ObjectSpec` lists the primitives of one object in its body frame (origin at the centre of
its bounding box in the resting pose, z up). MuJoCo collides a mesh as its convex hull, so every
object is built from boxes, cylinders, capsules, spheres and ellipsoids:

- boxes (cuboid, sugar, pudding box, small cube) are one box each; the Duplo brick is a box with two
  studs (its 42×30×30 mm includes the studs);
- the chips can is a solid cylinder and the small vial two (body and cap, d_max = the cap's 20 mm);
- the strawberry is an ellipsoid 55 × 43.8 × 43.8 mm lying on its side (its natural rest);
- the hollow objects grasped at their rims (§1.3.1: plastic bowl, hollow box, big funnel; also the
  funnel) are shells: a polygon of thin flat staves (16 round a cone or bowl wall, each as wide as
  its chord at the widest end so that the wall has no gaps), a ring of capsules along the rim, and a
  bottom plate or spout. The hollow box is a 3 mm bottom and four 3 mm walls, open on top;
- the bowling pin (h 170 mm; Table 1.1 gives no diameter: 52 mm belly, 22 mm neck, 34 mm head
  assumed, a toy pin's) is capsules and a sphere along its axis;
- the plastic toy (h 90 mm, "rather irregular surface") is a small figure: ellipsoid torso, sphere
  head, capsule arms and box feet;
- the teddy bear (h 170 mm, compliant but not soft enough to change shape, §1.3.1) sits: ellipsoid
  body, sphere head and ears, capsule arms and legs; its compliance is a soft contact
  (``solref`` 20 ms, ``solimp`` giving up to 8 mm), not a deformable body.

The mass is Table 1.1's, spread over the primitives by volume (uniform density, overlaps counted
twice: the total is exact, the inertia approximate). A solid primitive stands in for a hollow part
where only the outside can be touched (the chips can, the spouts). The chips can, the funnel and the
bowling pin are ``lying`` (footnote 3 of §1.3.2: always on their side; the axis along x here).
Dimensions the thesis does not give (funnel spout, bowl foot, wall thickness, the toy's and the
bear's proportions) are assumptions written below, not measurements.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field

from softlab.lazyimport import module

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

BOX, SPHERE, CAPSULE, CYLINDER, ELLIPSOID = "box", "sphere", "capsule", "cylinder", "ellipsoid"


@dataclass(frozen=True)
class Prim:
    """One primitive: ``kind``; ``size`` in MuJoCo's convention (half sizes; radius and half length for
    capsules and cylinders); ``pos`` (m) and ``axis`` (the primitive's local z, world of the object)."""

    kind: str
    size: tuple[float, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    spin: float = 0.0  # rad about ``axis`` after aligning z with it (orients a box's x)

    def volume(self) -> float:
        s = self.size
        if self.kind == BOX:
            return 8.0 * s[0] * s[1] * s[2]
        if self.kind == SPHERE:
            return 4.0 / 3.0 * math.pi * s[0] ** 3
        if self.kind == CAPSULE:
            return math.pi * s[0] ** 2 * 2.0 * s[1] + 4.0 / 3.0 * math.pi * s[0] ** 3
        if self.kind == CYLINDER:
            return math.pi * s[0] ** 2 * 2.0 * s[1]
        if self.kind == ELLIPSOID:
            return 4.0 / 3.0 * math.pi * s[0] * s[1] * s[2]
        raise ValueError(self.kind)

    def quat(self) -> np.ndarray:
        """w x y z rotating the primitive's z onto ``axis``, after ``spin`` about z."""
        return quat_mul(quat_z_to(self.axis), axis_angle_quat((0.0, 0.0, 1.0), self.spin))


@dataclass(frozen=True)
class ObjectSpec:
    """One object of Table 1.1."""

    name: str
    label: str  # Table 1.1's name
    size: tuple[float, ...]  # Table 1.1's numbers (m): d, h for round objects; l × w × h for boxes
    size_text: str  # as Table 1.1 prints it (mm)
    mass: float  # kg
    lying: bool  # footnote 3: always lying on its side
    extent: tuple[float, float, float]  # bounding box (m) of the model in its resting pose
    approximation: str
    prims: tuple[Prim, ...] = field(repr=False, default=())
    hollow: bool = False  # grasped at its rim (§1.3.1)
    soft: bool = False  # compliant contact (the teddy bear)
    ycb: bool = False  # from the YCB set (Table 1.1's caption)

    def densities(self) -> list[float]:
        """The mass of each primitive (kg), by volume."""
        vols = [p.volume() for p in self.prims]
        total = sum(vols)
        return [self.mass * v / total for v in vols]


# -- rotations (w x y z, MuJoCo's convention) --------------------------------------------------------
def axis_angle_quat(axis, angle: float) -> np.ndarray:
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * a])


def quat_mul(p, q) -> np.ndarray:
    w1, x1, y1, z1 = p
    w2, x2, y2, z2 = q
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def quat_z_to(axis) -> np.ndarray:
    """The shortest rotation taking +z onto ``axis``."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    c = float(a[2])
    if c > 1 - 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0])
    if c < -1 + 1e-12:
        return np.array([0.0, 1.0, 0.0, 0.0])
    cross = np.array([-a[1], a[0], 0.0])
    return axis_angle_quat(cross, math.acos(c))


def quat_to_mat(q) -> np.ndarray:
    w, x, y, z = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


# -- support functions: how far a primitive reaches along a direction ------------------------------
def support(kind: str, size, R: np.ndarray, pos, direction) -> float:
    """max over the primitive of ``x · direction`` (direction a unit vector; R the primitive's rotation)."""
    e = np.asarray(direction, float)
    local = np.asarray(R, float).T @ e
    c = float(np.dot(pos, e))
    s = size
    if kind == BOX:
        return c + float(np.abs(local) @ np.asarray(s[:3]))
    if kind == SPHERE:
        return c + float(s[0])
    if kind == CAPSULE:
        return c + abs(float(local[2])) * s[1] + s[0]
    if kind == CYLINDER:
        return c + abs(float(local[2])) * s[1] + s[0] * math.sqrt(max(0.0, 1.0 - float(local[2]) ** 2))
    if kind == ELLIPSOID:
        return c + float(np.linalg.norm(local * np.asarray(s[:3])))
    raise ValueError(kind)


def extent_of(prims) -> tuple[np.ndarray, np.ndarray]:
    """(lower corner, upper corner) of the primitives' bounding box (m, object frame)."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for p in prims:
        R = quat_to_mat(p.quat())
        for i in range(3):
            e = np.zeros(3)
            e[i] = 1.0
            hi[i] = max(hi[i], support(p.kind, p.size, R, p.pos, e))
            lo[i] = min(lo[i], -support(p.kind, p.size, R, p.pos, -e))
    return lo, hi


# -- shells --------------------------------------------------------------------------------------------
def _frustum_shell(r0: float, z0: float, r1: float, z1: float, n: int, wall: float, axis: int = 2,
                   rim_radius: float = 0.0) -> list[Prim]:
    """A conical wall from radius r0 at height z0 to r1 at z1 (along ``axis``): n flat staves, each as
    wide as the chord at the larger radius, their outer faces on the cone; with a capsule rim ring at
    the (z1, r1) end when ``rim_radius``."""
    out: list[Prim] = []
    # an inscribed polygon: the staves' outer faces meet at the circle of radius r at their corners
    a0, a1 = r0 * math.cos(math.pi / n), r1 * math.cos(math.pi / n)
    half_w = max(r0, r1) * math.sin(math.pi / n)
    slant = math.hypot(a1 - a0, z1 - z0)
    tilt = math.atan2(a1 - a0, z1 - z0)  # the wall leans out by this angle from the axis
    # the stave's centre sits half a wall inside the cone's surface, so the outer face is the surface
    rm, zm = (a0 + a1) / 2 - wall / 2 * math.cos(tilt), (z0 + z1) / 2 + wall / 2 * math.sin(tilt)

    def frame(v):  # object coordinates with the shell's axis along ``axis``
        x, y, z = v
        return (z, x, y) if axis == 0 else (x, y, z)

    for k in range(n):
        phi = 2 * math.pi * k / n
        radial = np.array([math.cos(phi), math.sin(phi), 0.0])
        tangent = np.array([-math.sin(phi), math.cos(phi), 0.0])
        along = math.sin(tilt) * radial + math.cos(tilt) * np.array([0.0, 0.0, 1.0])
        normal = np.cross(tangent, along)  # the stave's thin direction
        c = rm * radial + np.array([0.0, 0.0, zm])
        # box: x = tangent (half_w), y = along (slant/2), z = normal (wall/2)
        R = np.column_stack([tangent, along, normal])
        if axis == 0:
            P = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], float)
            R, c = P @ R, P @ c
        q = _mat_to_quat(R)
        out.append(_box_from_quat((half_w, slant / 2, wall / 2), tuple(c), q))
    if rim_radius:
        m = 2 * n
        rr, zr = r1 - rim_radius, z1 - rim_radius  # the ring's outside on the rim's circle and height
        for k in range(m):
            a, b = 2 * math.pi * k / m, 2 * math.pi * (k + 1) / m
            p = np.array(frame((rr * math.cos(a), rr * math.sin(a), zr)))
            q = np.array(frame((rr * math.cos(b), rr * math.sin(b), zr)))
            out.append(_capsule(p, q, rim_radius))
    return out


def _mat_to_quat(R: np.ndarray) -> np.ndarray:
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.asarray(q)
    return q / np.linalg.norm(q)


def _box_from_quat(half, pos, q) -> Prim:
    # express the quaternion as axis (the box's z) + spin about it, so Prim stays one representation
    R = quat_to_mat(q)
    z = R[:, 2]
    R0 = quat_to_mat(quat_z_to(z))
    x0 = R0[:, 0]
    spin = math.atan2(float(np.dot(np.cross(x0, R[:, 0]), z)), float(np.dot(x0, R[:, 0])))
    return Prim(BOX, tuple(float(h) for h in half), tuple(float(p) for p in pos), tuple(float(a) for a in z), spin)


def _capsule(p, q, r: float) -> Prim:
    p, q = np.asarray(p, float), np.asarray(q, float)
    d = q - p
    return Prim(CAPSULE, (r, float(np.linalg.norm(d)) / 2), tuple((p + q) / 2), tuple(d / np.linalg.norm(d)))


def _cyl_x(r: float, x0: float, x1: float, y: float = 0.0, z: float = 0.0) -> Prim:
    return Prim(CYLINDER, (r, (x1 - x0) / 2), ((x0 + x1) / 2, y, z), (1.0, 0.0, 0.0))


def _cyl_z(r: float, z0: float, z1: float, x: float = 0.0, y: float = 0.0) -> Prim:
    return Prim(CYLINDER, (r, (z1 - z0) / 2), (x, y, (z0 + z1) / 2))


def _centred(prims: list[Prim]) -> tuple[tuple[Prim, ...], tuple[float, float, float]]:
    """Shift the primitives so the bounding box is centred on the origin; (prims, extent)."""
    lo, hi = extent_of(prims)
    c = (lo + hi) / 2
    moved = tuple(Prim(p.kind, p.size, tuple(float(v) for v in np.asarray(p.pos) - c), p.axis, p.spin) for p in prims)
    ext = hi - lo
    return moved, (float(ext[0]), float(ext[1]), float(ext[2]))


WALL = 0.003  # m, wall thickness of the hollow objects (assumed)
STAVES = 16


def _funnel() -> list[Prim]:
    # d 140, h 140: cone from the rim (r 70 mm) to a throat r 12 mm over 85 mm, spout r 12 mm × 55 mm (assumed)
    cone = _frustum_shell(0.012, 0.0, 0.070, 0.085, STAVES, WALL, axis=0, rim_radius=0.003)
    return cone + [_cyl_x(0.012, -0.055, 0.0)]


def _big_funnel() -> list[Prim]:
    # d 150, h 70, standing on its spout, rim up: cone r 20 → 75 mm over 55 mm, spout foot r 20 × 15 mm (assumed)
    return _frustum_shell(0.020, 0.015, 0.075, 0.070, STAVES, WALL, rim_radius=0.003) + [_cyl_z(0.020, 0.0, 0.015)]


def _bowl() -> list[Prim]:
    # d 200, h 75: wall from r 50 mm at the bottom to the rim r 100 mm; bottom disc r 52 mm × 3 mm (assumed)
    return _frustum_shell(0.050, 0.0, 0.100, 0.075, STAVES, WALL, rim_radius=0.003) + [_cyl_z(0.052, 0.0, WALL)]


def _hollow_box() -> list[Prim]:
    lx, ly, h, t = 0.110, 0.0825, 0.045, WALL
    return [
        Prim(BOX, (lx, ly, t / 2), (0.0, 0.0, t / 2)),
        Prim(BOX, (lx, t / 2, h / 2), (0.0, ly - t / 2, h / 2)),
        Prim(BOX, (lx, t / 2, h / 2), (0.0, -ly + t / 2, h / 2)),
        Prim(BOX, (t / 2, ly, h / 2), (lx - t / 2, 0.0, h / 2)),
        Prim(BOX, (t / 2, ly, h / 2), (-lx + t / 2, 0.0, h / 2)),
    ]


def _bowling_pin() -> list[Prim]:
    # h 170 along x: belly r 26 mm, shoulder r 18, neck r 11, head sphere r 17 (assumed toy proportions)
    return [
        _capsule((-0.059, 0, 0), (-0.030, 0, 0), 0.026),
        _capsule((-0.025, 0, 0), (0.015, 0, 0), 0.018),
        _capsule((0.015, 0, 0), (0.052, 0, 0), 0.011),
        Prim(SPHERE, (0.017,), (0.068, 0.0, 0.0)),
    ]


def _toy() -> list[Prim]:
    # h 90: a small figure, torso 50 × 40 × 50 mm, head r 18, arms, feet (assumed)
    return [
        Prim(ELLIPSOID, (0.025, 0.020, 0.025), (0.0, 0.0, 0.040)),
        Prim(SPHERE, (0.018,), (0.0, 0.0, 0.072)),
        _capsule((0.0, 0.022, 0.050), (0.010, 0.040, 0.030), 0.007),
        _capsule((0.0, -0.022, 0.050), (0.010, -0.040, 0.030), 0.007),
        Prim(BOX, (0.016, 0.010, 0.008), (0.004, 0.012, 0.008)),
        Prim(BOX, (0.016, 0.010, 0.008), (0.004, -0.012, 0.008)),
    ]


def _teddy() -> list[Prim]:
    # h 170, sitting: body 90 × 80 × 100 mm, head r 35 (top at 170), ears r 12, arms, legs forward (assumed)
    return [
        Prim(ELLIPSOID, (0.045, 0.040, 0.050), (0.0, 0.0, 0.050)),
        Prim(SPHERE, (0.035,), (0.0, 0.0, 0.132)),
        Prim(SPHERE, (0.012,), (0.0, 0.026, 0.158)),
        Prim(SPHERE, (0.012,), (0.0, -0.026, 0.158)),
        _capsule((0.0, 0.040, 0.080), (0.030, 0.058, 0.045), 0.013),
        _capsule((0.0, -0.040, 0.080), (0.030, -0.058, 0.045), 0.013),
        _capsule((0.015, 0.025, 0.016), (0.070, 0.030, 0.016), 0.016),
        _capsule((0.015, -0.025, 0.016), (0.070, -0.030, 0.016), 0.016),
    ]


def _vial() -> list[Prim]:
    # d_max 20 (the cap), h 50: body r 8.5 mm to 38 mm, cap r 10 mm × 12 mm (assumed)
    return [_cyl_z(0.0085, 0.0, 0.038), _cyl_z(0.010, 0.038, 0.050)]


def _duplo() -> list[Prim]:
    # 42 × 30 × 30 including two studs r 4.7 mm × 4.5 mm on top
    return [Prim(BOX, (0.021, 0.015, 0.01275), (0.0, 0.0, 0.01275)),
            _cyl_z(0.0047, 0.0255, 0.030, x=0.0105), _cyl_z(0.0047, 0.0255, 0.030, x=-0.0105)]


def _spec(name, label, size, size_text, mass, prims: Callable[[], list[Prim]], approximation, *, lying=False,
          hollow=False, soft=False, ycb=False) -> tuple[str, Callable[[], ObjectSpec]]:
    """(name, a maker of the object's spec): the primitives are built and centred when first asked for."""
    def make() -> ObjectSpec:
        centred, ext = _centred(list(prims()))
        return ObjectSpec(name, label, tuple(size), size_text, mass, lying, ext, approximation, centred, hollow, soft,
                          ycb)

    return name, make


class _Catalogue(Mapping):
    """Table 1.1 by name. The names are known at import; each object's primitives (numpy) are built at its
    first lookup, so a command that only checks a name (``softlab validate``) imports no numpy."""

    def __init__(self, makers: list[tuple[str, Callable[[], ObjectSpec]]]):
        self._makers = dict(makers)
        self._built: dict[str, ObjectSpec] = {}
        self._lock = threading.Lock()  # one spec per object even when two threads ask first at once

    def __getitem__(self, name: str) -> ObjectSpec:
        got = self._built.get(name)
        if got is None:
            make = self._makers[name]  # a KeyError for an unknown name, as a dict's
            with self._lock:
                got = self._built.get(name)
                if got is None:
                    got = self._built[name] = make()
        return got

    def __iter__(self) -> Iterator[str]:
        return iter(self._makers)

    def __len__(self) -> int:
        return len(self._makers)

    def __contains__(self, name: object) -> bool:
        return name in self._makers


OBJECTS: Mapping[str, ObjectSpec] = _Catalogue([
    _spec("chips_can", "chips can", (0.075, 0.250), "d = 75, h = 250", 0.205,
          lambda: [_cyl_x(0.0375, -0.125, 0.125)], "solid cylinder, lying (footnote 3)", lying=True, ycb=True),
    _spec("cuboid_box", "cuboid box", (0.200, 0.100, 0.040), "200 × 100 × 40", 0.051,
          lambda: [Prim(BOX, (0.100, 0.050, 0.020))], "box on its largest face"),
    _spec("sugar_box", "sugar box", (0.175, 0.089, 0.038), "175 × 89 × 38", 0.514,
          lambda: [Prim(BOX, (0.0875, 0.0445, 0.019))], "box on its largest face", ycb=True),
    _spec("pudding_box", "pudding box", (0.110, 0.089, 0.035), "110 × 89 × 35", 0.187,
          lambda: [Prim(BOX, (0.055, 0.0445, 0.0175))], "box on its largest face", ycb=True),
    _spec("funnel", "funnel", (0.140, 0.140), "d = 140, h = 140", 0.045, _funnel,
          "16-stave cone shell (3 mm) + capsule rim + solid spout (r 12 × 55 mm assumed), lying (footnote 3)",
          lying=True, hollow=True),
    _spec("bowling_pin", "bowling pin", (0.170,), "h = 170", 0.017, _bowling_pin,
          "capsules + head sphere (diameters assumed: belly 52, neck 22, head 34 mm), lying (footnote 3)",
          lying=True),
    _spec("big_funnel", "big funnel", (0.150, 0.070), "d = 150, h = 70", 0.096, _big_funnel,
          "16-stave cone shell (3 mm) + capsule rim, standing rim up on a solid spout foot (r 20 × 15 mm assumed)",
          hollow=True),
    _spec("plastic_bowl", "plastic bowl", (0.200, 0.075), "d = 200, h = 75", 0.084, _bowl,
          "16-stave wall (3 mm, r 50 → 100 mm) + capsule rim + bottom disc", hollow=True),
    _spec("hollow_box", "hollow box", (0.220, 0.165, 0.045), "220 × 165 × 45", 0.052, _hollow_box,
          "open-top box: 3 mm bottom and four 3 mm walls", hollow=True),
    _spec("plastic_toy", "plastic toy", (0.090,), "h = 90", 0.066, _toy,
          "figure of primitives: ellipsoid torso, sphere head, capsule arms, box feet (proportions assumed)"),
    _spec("teddy_bear", "teddy bear", (0.170,), "h = 170", 0.111, _teddy,
          "sitting figure of primitives (ellipsoid body, spheres, capsules); compliance as a soft contact",
          soft=True),
    _spec("small_cube", "small cube", (0.025,), "h = 25", 0.008, lambda: [Prim(BOX, (0.0125, 0.0125, 0.0125))],
          "cube", ycb=True),
    _spec("lego_duplo", "Lego Duplo piece", (0.042, 0.030, 0.030), "42 × 30 × 30", 0.013, _duplo,
          "box + two studs (the 30 mm height includes them)", ycb=True),
    _spec("strawberry", "strawberry", (0.055, 0.0438), "55 × 43.8", 0.018,
          lambda: [Prim(ELLIPSOID, (0.0275, 0.0219, 0.0219))], "ellipsoid 55 × 43.8 × 43.8 mm on its side", ycb=True),
    _spec("small_vial", "small vial", (0.020, 0.050), "d_max = 20, h = 50", 0.015, _vial,
          "two cylinders: body r 8.5 mm, cap r 10 mm × 12 mm (assumed)"),
])

#: Table 1.1's order (Exp. 1 uses the first 11)
TABLE_1_1 = tuple(OBJECTS)

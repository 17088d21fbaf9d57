"""Contact models of cooperative grasping (thesis §4.2): hard finger, soft finger, Extended Patch.

Pure functions, SI units (N, N·m, m, Pa). Sign conventions (see
docs/ch4_science.md for the derivation and how they relate to the thesis):

- The *contact wrench* ``λ_c = [f, m]`` is the wrench the plate applies to the
  object, reduced to the patch origin C (the patch centroid for the
  rectangle). This is the reading of Eqs. 4.1–4.2 ("the plate applies λ_c").
- The *patch frame* has its origin in C, ``z`` along the plate's outward
  normal **n** (from the plate into the object), ``x`` and ``y`` along the
  plate's edges, right-handed. The normal force ``f_n = f·n`` is positive
  while the plate pushes on the object.
- The pressure ``p`` is positive in compression; a patch element ``dS`` at
  ``(x, y)`` pushes the object with ``p ẑ dS``. Hence, by the cross product,

      f_z = ∫ p dS,   m_x = ∫ p y dS,   m_y = -∫ p x dS.

  The thesis's Eqs. 4.5–4.7 have the opposite signs on f_z and m_x because its
  ``z`` points into the plate; its printed Eq. 4.8 agrees with neither frame
  and has 3 where the integrals give 12 (docs/ch4_science.md).

The linear pressure law ``p = p0 + a x + b y`` (Eq. 4.4) follows from the three
integrals; for a rectangle l1 × l2 centred in C it is

    p = f_z / (l1 l2) - 12 m_y x / (l1³ l2) + 12 m_x y / (l1 l2³).

The same law is solved for any convex polygonal patch from its area and first
and second moments; the extremes of a linear field on a convex polygon are at
its vertices, so contact holds (Eq. 4.9) while ``p > 0`` at every vertex.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


from softlab.lazyimport import module
from softlab.errors import SoftlabError

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

#: below this magnitude (N or N·m) a tangential component has no direction
TANGENTIAL_EPS = 1e-9


# --------------------------------------------------------------------------
# validation helpers


def _vec(value, n: int, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (n,):
        raise SoftlabError(f"{what} must have {n} components, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise SoftlabError(f"{what} must be finite, got {arr.tolist()}")
    return arr


def unit_normal(normal) -> np.ndarray:
    """The normal as a unit 3-vector; a zero or non-finite normal is refused."""
    n = _vec(normal, 3, "normal")
    norm = float(np.linalg.norm(n))
    if norm < 1e-12:
        raise SoftlabError("normal must not be the zero vector", hint="e.g. --normal 0,0,1")
    return n / norm


def check_patch(l1: float, l2: float) -> tuple[float, float]:
    """Validate the sides of a rectangular patch (m)."""
    l1, l2 = float(l1), float(l2)
    if not (math.isfinite(l1) and math.isfinite(l2)) or l1 <= 0 or l2 <= 0:
        raise SoftlabError(
            f"patch sides must be positive lengths in m, got {l1:g} x {l2:g}",
            hint="e.g. --patch 0.1,0.1 for a 10 cm square plate",
        )
    return l1, l2


# --------------------------------------------------------------------------
# point contacts (§4.2.2)


def normal_tangential(f, n) -> tuple[float, float, np.ndarray | None]:
    """Split a force (or moment) into its normal part along unit ``n`` and its tangential magnitude.

    Returns ``(f_n, f_t, t)`` with ``f_n = f·n``, ``t = ((n × f) × n) / |n × f|``
    (the unit tangential direction of Alg. 1 line 3; note ``|(n×f)×n| = |n×f|``
    for unit n) and ``f_t = f·t ≥ 0``. ``t`` is None when the tangential part
    is below TANGENTIAL_EPS: it has no direction then.
    """
    f = np.asarray(f, dtype=float)
    n = np.asarray(n, dtype=float)
    f_n = float(f @ n)
    tan = f - f_n * n
    f_t = float(np.linalg.norm(tan))
    if f_t < TANGENTIAL_EPS:
        return f_n, 0.0, None
    return f_n, f_t, tan / f_t


def in_friction_cone(f, n, mu_s: float) -> bool:
    """Hard finger (single point with friction): ``f ∈ FC`` of Eq. 4.3, i.e. f_n ≥ 0 and f_t ≤ μ_s f_n."""
    f_n, f_t, _ = normal_tangential(_vec(f, 3, "force"), unit_normal(n))
    return f_n >= 0.0 and f_t <= mu_s * f_n


def soft_finger_holds(f, m, n, mu_s: float, mu_t: float) -> bool:
    """Soft finger (§4.2.2.2): friction cone plus the torsional limit |m·n| ≤ μ_t f_n.

    μ_t is a length (m): the torsional moment is bounded by a force times a
    lever. The limit is on the magnitude, whichever way the torsion points.
    """
    n = unit_normal(n)
    f = _vec(f, 3, "force")
    m = _vec(m, 3, "moment")
    f_n, f_t, _ = normal_tangential(f, n)
    return f_n >= 0.0 and f_t <= mu_s * f_n and abs(float(m @ n)) <= mu_t * f_n


# --------------------------------------------------------------------------
# patch geometry


@dataclass(frozen=True)
class Patch:
    """A flat convex polygonal patch in the patch frame (m), vertices counter-clockwise.

    Holds the area integrals the Extended Patch law needs: ``area = ∫dS``,
    ``sx = ∫x dS``, ``sy = ∫y dS``, ``jxx = ∫x² dS``, ``jyy = ∫y² dS``,
    ``jxy = ∫xy dS`` (about the frame origin C, not necessarily the centroid).
    """

    vertices: np.ndarray  # (k, 2)
    area: float
    sx: float
    sy: float
    jxx: float
    jyy: float
    jxy: float

    @property
    def centroid(self) -> np.ndarray:
        return np.array([self.sx / self.area, self.sy / self.area])

    def gram(self) -> np.ndarray:
        """The symmetric matrix G with G·[p0, a, b] = [∫p, ∫p x, ∫p y] for p = p0 + a x + b y."""
        return np.array(
            [
                [self.area, self.sx, self.sy],
                [self.sx, self.jxx, self.jxy],
                [self.sy, self.jxy, self.jyy],
            ]
        )


def polygon_patch(vertices) -> Patch:
    """A convex polygonal patch from its vertices (m, (k, 2), k ≥ 3), in either winding.

    Area and moments by Green's theorem over the edges (exact for polygons).
    Refuses non-convex, degenerate or self-intersecting outlines.
    """
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
        raise SoftlabError("a patch polygon needs at least 3 vertices given as (x, y) pairs in m")
    if not np.all(np.isfinite(v)):
        raise SoftlabError("patch vertices must be finite")
    x, y = v[:, 0], v[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    c = x * yn - xn * y
    area = 0.5 * float(c.sum())
    if area < 0:  # clockwise: reverse so the integrals come out positive
        return polygon_patch(v[::-1])
    scale = float(np.max(np.abs(v))) or 1.0
    if area <= 1e-12 * scale * scale:
        raise SoftlabError("patch polygon has no area (collinear or repeated vertices)")
    # convexity: every turn has the same (left) sense
    ex, ey = xn - x, yn - y
    turn = ex * np.roll(ey, -1) - ey * np.roll(ex, -1)
    if np.any(turn < -1e-12 * scale * scale):
        raise SoftlabError(
            "patch polygon must be convex",
            hint="the pressure extremes are at the vertices only for a convex patch; use its convex hull",
        )
    sx = float(((x + xn) * c).sum()) / 6.0
    sy = float(((y + yn) * c).sum()) / 6.0
    jxx = float(((x * x + x * xn + xn * xn) * c).sum()) / 12.0
    jyy = float(((y * y + y * yn + yn * yn) * c).sum()) / 12.0
    jxy = float(((x * yn + 2 * x * y + 2 * xn * yn + xn * y) * c).sum()) / 24.0
    return Patch(v.copy(), area, sx, sy, jxx, jyy, jxy)


def rectangle_patch(l1: float, l2: float) -> Patch:
    """The l1 × l2 rectangle centred in C, x along l1; vertices P1..P4 counter-clockwise from (+,+)."""
    l1, l2 = check_patch(l1, l2)
    h1, h2 = 0.5 * l1, 0.5 * l2
    return polygon_patch([[h1, h2], [-h1, h2], [-h1, -h2], [h1, -h2]])


def rectangle_corners(l1: float, l2: float) -> np.ndarray:
    """Corners P1..P4 of the l1 × l2 plate: (+,+), (−,+), (−,−), (+,−) (m)."""
    h1, h2 = 0.5 * float(l1), 0.5 * float(l2)
    return np.array([[h1, h2], [-h1, h2], [-h1, -h2], [h1, -h2]])


# --------------------------------------------------------------------------
# Extended Patch pressure (Eqs. 4.4–4.9)


def pressure_coefficients(f_z: float, m_x: float, m_y: float, patch: Patch) -> tuple[float, float, float]:
    """Coefficients (p0, a, b) of p = p0 + a x + b y (Eq. 4.4) from the normal force and tangential moments.

    Solves the softlab-frame counterparts of Eqs. 4.5–4.7,
    ``∫p = f_z``, ``∫p x = -m_y``, ``∫p y = m_x``, with the patch's area and
    first and second moments (any convex polygon; p0 is the pressure at C).
    """
    rhs = np.array([f_z, -m_y, m_x], dtype=float)
    p0, a, b = np.linalg.solve(patch.gram(), rhs)
    return float(p0), float(a), float(b)


def rectangle_pressure_coefficients(f_z: float, m_x: float, m_y: float, l1: float, l2: float) -> tuple[float, float, float]:
    """Closed form of :func:`pressure_coefficients` for the rectangle centred in C (corrected Eq. 4.8).

    ``p0 = f_z/(l1 l2)``, ``a = -12 m_y/(l1³ l2)``, ``b = 12 m_x/(l1 l2³)``.
    """
    l1, l2 = check_patch(l1, l2)
    return f_z / (l1 * l2), -12.0 * m_y / (l1**3 * l2), 12.0 * m_x / (l1 * l2**3)


def thesis_eq_4_8(f_cz: float, m_cx: float, m_cy: float, l1: float, l2: float, x, y):
    """Eq. 4.8 exactly as printed in the thesis (for comparison only; softlab does not use it).

    ``p = f_cz/(l1 l2) + 3 m_cy x/(l1³ l2) + 3 m_cx y/(l1 l2³)``.
    """
    return f_cz / (l1 * l2) + 3.0 * m_cy * np.asarray(x) / (l1**3 * l2) + 3.0 * m_cx * np.asarray(y) / (l1 * l2**3)


def pressure_at(wrench, patch: Patch, points) -> np.ndarray:
    """Pressure (Pa) of the Extended Patch law at the given points (m, (k, 2)) for a contact wrench.

    ``wrench`` is ``[fx, fy, fz, mx, my, mz]`` in the patch frame (only fz, mx,
    my shape the pressure).
    """
    w = _vec(wrench, 6, "wrench")
    p0, a, b = pressure_coefficients(w[2], w[3], w[4], patch)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    return p0 + a * pts[:, 0] + b * pts[:, 1]


def pressure_at_corners(wrench, patch: Patch | None = None, l1: float | None = None, l2: float | None = None) -> np.ndarray:
    """Pressure at the patch's vertices (Pa): Eq. 4.8 at P1..P4 for a rectangle, any convex polygon otherwise.

    Give either a ``patch`` or the rectangle's sides ``l1, l2`` (m).
    """
    if patch is None:
        if l1 is None or l2 is None:
            raise SoftlabError("give a patch or both rectangle sides")
        patch = rectangle_patch(l1, l2)
    return pressure_at(wrench, patch, patch.vertices)


def contact_holds(wrench, patch: Patch) -> bool:
    """Eq. 4.9 checked where it matters: p > 0 at every vertex of the convex patch."""
    return bool(np.min(pressure_at_corners(wrench, patch)) > 0.0)


# --------------------------------------------------------------------------
# torsional friction


def _edge_r_integral(p, q) -> float:
    """∫ r dA over the triangle (0, p, q), signed by orientation: ∫ R(ψ)³/3 dψ with R = h / cos ψ."""
    px, py = p
    qx, qy = q
    cross = px * qy - py * qx
    ex, ey = qx - px, qy - py
    length = math.hypot(ex, ey)
    if length == 0.0 or cross == 0.0:
        return 0.0
    h = abs(cross) / length  # distance of the edge's line from the origin
    # ψ measured from the foot of the perpendicular, along the edge direction
    tp = (px * ex + py * ey) / length / h
    tq = (qx * ex + qy * ey) / length / h

    def anti(t: float) -> float:  # ∫ sec³ψ dψ with tan ψ = t
        s = math.sqrt(1.0 + t * t)
        return 0.5 * (s * t + math.log(s + t))

    val = h**3 / 3.0 * (anti(tq) - anti(tp))
    return math.copysign(abs(val), cross)


def mean_distance(patch: Patch, origin=(0.0, 0.0)) -> float:
    """Mean distance (m) of the patch's points from ``origin`` (inside the patch); exact for polygons."""
    o = np.asarray(origin, dtype=float)
    v = patch.vertices - o
    total = 0.0
    for i in range(len(v)):
        total += _edge_r_integral(v[i], v[(i + 1) % len(v)])
    return total / patch.area


def torsional_friction_length(mu_s: float, patch: Patch) -> float:
    """μ_t (m) of a patch under uniform pressure with local Coulomb friction μ_s: μ_s × mean distance from C.

    A rigid rotation about the normal through C slides every element, so the
    friction moment at the onset of spin is ``∫ μ_s p r dS``; with the
    uniform pressure of a pure normal load this is ``μ_s f_n · mean(r)``. For a
    square of side l, mean(r) = l (√2 + ln(1 + √2)) / 6 ≈ 0.3826 l.
    """
    if not mu_s > 0:
        raise SoftlabError(f"mu_s must be positive, got {mu_s}")
    return float(mu_s) * mean_distance(patch)


def section_modulus(patch: Patch) -> float:
    """Smallest elastic section modulus (m³) of the patch about axes through C along x and y.

    The moment about x that takes the pressure at the farthest edge from p0
    to zero is ``p0 · jyy / max|y|`` (likewise about y): it converts a pressure
    (Pa) into a moment (N·m). softlab's default k_mb of Alg. 2 is this value.
    For the rectangle it is min(l1 l2², l2 l1²) / 6.
    """
    wx = patch.jyy / float(np.max(np.abs(patch.vertices[:, 1])))
    wy = patch.jxx / float(np.max(np.abs(patch.vertices[:, 0])))
    return min(wx, wy)


# --------------------------------------------------------------------------
# polygon geometry on plain floats (the transport world's contact region, clipped every physics step)


def clip_polygon(poly, c0: float, cx: float, cy: float):
    """The part of a convex polygon where c0 + cx x + cy y >= 0 (Sutherland-Hodgman, one half-plane)."""
    vals = [c0 + cx * x + cy * y for x, y in poly]
    if min(vals) >= 0.0:
        return poly
    if max(vals) <= 0.0:
        return ()
    out = []
    # each edge a -> b: a if kept, then the edge's crossing of the line
    for (ax, ay), fa, (bx, by), fb in zip(poly, vals, poly[1:] + poly[:1], vals[1:] + vals[:1]):
        if fa >= 0.0:
            out.append((ax, ay))
            if fb < 0.0:
                t = fa / (fa - fb)
                out.append((ax + t * (bx - ax), ay + t * (by - ay)))
        elif fb >= 0.0:
            t = fa / (fa - fb)
            out.append((ax + t * (bx - ax), ay + t * (by - ay)))
    return tuple(out)


def polygon_moments(poly) -> tuple[float, float, float, float, float, float]:
    """Area and first/second moments (A, ∫x, ∫y, ∫x², ∫y², ∫xy) of a counter-clockwise polygon (Green's theorem)."""
    A = Sx = Sy = Ixx = Iyy = Ixy = 0.0
    x0, y0 = poly[0]
    for x1, y1 in poly[1:] + poly[:1]:
        c = x0 * y1 - x1 * y0
        A += c
        Sx += (x0 + x1) * c
        Sy += (y0 + y1) * c
        Ixx += (x0 * x0 + x0 * x1 + x1 * x1) * c
        Iyy += (y0 * y0 + y0 * y1 + y1 * y1) * c
        Ixy += (x0 * y1 + 2 * x0 * y0 + 2 * x1 * y1 + x1 * y0) * c
        x0, y0 = x1, y1
    return A / 2, Sx / 6, Sy / 6, Ixx / 12, Iyy / 12, Ixy / 24

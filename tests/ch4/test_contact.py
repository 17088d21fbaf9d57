"""Contact models of thesis §4.2: friction cone, soft finger, Extended Patch pressure on rectangles and polygons."""

import math

import numpy as np
import pytest

from softlab.errors import SoftlabError
from softlab_plugins.methods.cooperative_grasp import contact as c


def elastic_patch(l1, l2, d0, alpha, beta, k=2.0e6, n=600):
    """An elastic-foundation patch: p = k·δ with the plane penetration δ = d0 + αx + βy on an n×n midpoint grid.

    Returns the grid pressure and the resultants integrated numerically in
    softlab's frame (force on the object p ẑ dS): f_z = ∫p, m_x = ∫p y, m_y = -∫p x.
    """
    xs = (np.arange(n) + 0.5) / n * l1 - l1 / 2
    ys = (np.arange(n) + 0.5) / n * l2 - l2 / 2
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    p = k * (d0 + alpha * X + beta * Y)
    dA = (l1 / n) * (l2 / n)
    return X, Y, p, float(p.sum() * dA), float((p * Y).sum() * dA), float(-(p * X).sum() * dA)


def test_pressure_law_recovers_an_elastic_patch():
    """Coefficients from Eqs. 4.5-4.7 (softlab frame) recover k·δ of a discretised elastic foundation."""
    l1, l2, k = 0.12, 0.08, 2.0e6
    d0, alpha, beta = 1e-3, 4e-3, -7e-3  # m, m/m: penetration stays positive on the patch
    X, Y, p, f_z, m_x, m_y = elastic_patch(l1, l2, d0, alpha, beta, k)
    p0, a, b = c.pressure_coefficients(f_z, m_x, m_y, c.rectangle_patch(l1, l2))
    assert p0 == pytest.approx(k * d0, rel=1e-5)
    assert a == pytest.approx(k * alpha, rel=1e-4)
    assert b == pytest.approx(k * beta, rel=1e-4)
    # and the closed form (the corrected Eq. 4.8) gives the same
    assert np.allclose(c.rectangle_pressure_coefficients(f_z, m_x, m_y, l1, l2), (p0, a, b), rtol=1e-12)


def test_printed_eq_4_8_disagrees_with_its_own_integrals():
    """The thesis's Eqs. 4.5-4.7 (its frame: f_cz = -∫p, m_cx = -∫p y, m_cy = ∫p x) solved exactly give
    p = -f_cz/A + 12 m_cy x/(l1³ l2) - 12 m_cx y/(l1 l2³); the printed Eq. 4.8 has +, +3, +3."""
    l1, l2, k = 0.10, 0.06, 1.0e6
    d0, alpha, beta = 2e-3, 5e-3, 8e-3
    X, Y, p, f_z, m_x, m_y = elastic_patch(l1, l2, d0, alpha, beta, k)
    f_cz, m_cx, m_cy = -f_z, -m_x, -m_y  # the thesis's frame: z into the plate
    derived = -f_cz / (l1 * l2) + 12 * m_cy * X / (l1**3 * l2) - 12 * m_cx * Y / (l1 * l2**3)
    assert np.allclose(derived, p, rtol=1e-4)
    printed = c.thesis_eq_4_8(f_cz, m_cx, m_cy, l1, l2, X, Y)
    assert not np.allclose(printed, p, rtol=0.1)
    # term by term: mean-pressure sign flipped, x term sign agrees but a quarter, y term sign flipped and a quarter
    assert c.thesis_eq_4_8(f_cz, 0, 0, l1, l2, 0, 0) == pytest.approx(-k * d0, rel=1e-5)
    slope_x = c.thesis_eq_4_8(0, 0, m_cy, l1, l2, 1.0, 0) - c.thesis_eq_4_8(0, 0, m_cy, l1, l2, 0, 0)
    slope_y = c.thesis_eq_4_8(0, m_cx, 0, l1, l2, 0, 1.0) - c.thesis_eq_4_8(0, m_cx, 0, l1, l2, 0, 0)
    assert slope_x == pytest.approx(k * alpha / 4, rel=1e-4)
    assert slope_y == pytest.approx(-k * beta / 4, rel=1e-4)


def test_middle_third_rule():
    """Kern of a rectangle (strength of materials): an eccentric normal load at l2/6 just reaches p = 0 at an edge."""
    l1, l2, f = 0.1, 0.08, 20.0
    patch = c.rectangle_patch(l1, l2)
    p = c.pressure_at_corners([0, 0, f, f * l2 / 6, 0, 0], patch)
    assert np.min(p) == pytest.approx(0.0, abs=1e-9)
    assert np.max(p) == pytest.approx(2 * f / (l1 * l2))
    assert not c.contact_holds([0, 0, f, f * l2 / 6 * 1.01, 0, 0], patch)
    assert c.contact_holds([0, 0, f, f * l2 / 6 * 0.99, 0, 0], patch)
    # about y the eccentricity is l1/6 and a positive m_y lifts the +x edge (m_y = -∫p x)
    p = c.pressure_at([0, 0, f, 0, f * l1 / 6, 0], patch, [[l1 / 2, 0], [-l1 / 2, 0]])
    assert p == pytest.approx([0.0, 2 * f / (l1 * l2)], abs=1e-9)


def test_polygon_moments_of_an_offset_rectangle():
    """Green's-theorem moments against the elementary integrals of a rectangle [x0,x1]×[y0,y1] off the origin."""
    x0, x1, y0, y1 = -0.02, 0.07, 0.01, 0.05
    patch = c.polygon_patch([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    w, h = x1 - x0, y1 - y0
    assert patch.area == pytest.approx(w * h)
    assert patch.sx == pytest.approx(h * (x1**2 - x0**2) / 2)
    assert patch.sy == pytest.approx(w * (y1**2 - y0**2) / 2)
    assert patch.jxx == pytest.approx(h * (x1**3 - x0**3) / 3)
    assert patch.jyy == pytest.approx(w * (y1**3 - y0**3) / 3)
    assert patch.jxy == pytest.approx((x1**2 - x0**2) * (y1**2 - y0**2) / 4)
    clockwise = c.polygon_patch([[x0, y0], [x0, y1], [x1, y1], [x1, y0]])
    assert clockwise.area == pytest.approx(patch.area) and clockwise.jxy == pytest.approx(patch.jxy)


def test_rectangle_is_the_polygon_special_case():
    rng = np.random.default_rng(4)
    l1, l2 = 0.13, 0.07
    rect = c.rectangle_patch(l1, l2)
    for _ in range(50):
        fz, mx, my = rng.normal(size=3) * [20, 1, 1]
        general = c.pressure_coefficients(fz, mx, my, rect)
        closed = c.rectangle_pressure_coefficients(fz, mx, my, l1, l2)
        assert np.allclose(general, closed, rtol=1e-10, atol=1e-9)
    assert np.allclose(c.pressure_at_corners([0, 0, 9, 0.1, -0.2, 0], l1=l1, l2=l2),
                       c.pressure_at([0, 0, 9, 0.1, -0.2, 0], rect, c.rectangle_corners(l1, l2)))


def test_polygon_law_recovers_an_elastic_patch_and_extremes_are_at_vertices():
    """A hexagonal elastic patch integrated numerically over a fine masked grid; min over the inside ≥ min over vertices."""
    ang = np.linspace(0, 2 * np.pi, 7)[:-1] + 0.3
    verts = np.c_[0.05 * np.cos(ang) + 0.004, 0.035 * np.sin(ang) - 0.002]
    patch = c.polygon_patch(verts)
    k, d0, alpha, beta = 1e6, 1e-3, 6e-3, -4e-3
    n = 1500
    xs = np.linspace(-0.06, 0.06, n)
    ys = np.linspace(-0.05, 0.05, n)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    inside = np.ones_like(X, dtype=bool)
    for i in range(6):
        (ax, ay), (bx, by) = verts[i], verts[(i + 1) % 6]
        inside &= (bx - ax) * (Y - ay) - (by - ay) * (X - ax) >= 0
    dA = (xs[1] - xs[0]) * (ys[1] - ys[0])
    p = np.where(inside, k * (d0 + alpha * X + beta * Y), 0.0)
    f_z, m_x, m_y = p.sum() * dA, (p * Y).sum() * dA, -(p * X).sum() * dA
    p0, a, b = c.pressure_coefficients(f_z, m_x, m_y, patch)
    assert p0 == pytest.approx(k * d0, rel=5e-3)
    assert a == pytest.approx(k * alpha, rel=5e-3)
    assert b == pytest.approx(k * beta, rel=5e-3)
    w = [0, 0, 15.0, 0.3, -0.2, 0]
    inner = c.pressure_at(w, patch, np.c_[X[inside], Y[inside]])
    corners = c.pressure_at_corners(w, patch)
    assert inner.min() >= corners.min() - 1e-9
    assert inner.max() <= corners.max() + 1e-9


def test_bad_patches_are_refused():
    with pytest.raises(SoftlabError):
        c.rectangle_patch(0.1, 0.0)
    with pytest.raises(SoftlabError):
        c.rectangle_patch(-0.1, 0.1)
    with pytest.raises(SoftlabError, match="convex"):
        c.polygon_patch([[0, 0], [1, 0], [0.2, 0.2], [0, 1]])
    with pytest.raises(SoftlabError, match="area"):
        c.polygon_patch([[0, 0], [1, 0], [2, 0]])


def test_friction_cone_and_soft_finger():
    """Eq. 4.3 and the torsional limit |m_z| ≤ μ_t f_n, whichever way the torsion points."""
    n = [0, 0, 1]
    assert c.in_friction_cone([0.5, 0, 1.0], n, 0.6)
    assert not c.in_friction_cone([0.7, 0, 1.0], n, 0.6)
    assert not c.in_friction_cone([0.0, 0, -1.0], n, 0.6)
    assert c.in_friction_cone([0.0, -0.4, 0.8], n, 0.6)
    tilted = np.array([0, 1, 1]) / math.sqrt(2)
    f = 10 * tilted + 3 * np.array([1, 0, 0])
    assert c.in_friction_cone(f, tilted, 0.31) and not c.in_friction_cone(f, tilted, 0.29)
    for sign in (1, -1):
        assert c.soft_finger_holds([0, 0, 10], [0, 0, sign * 0.19], n, 0.5, 0.02)
        assert not c.soft_finger_holds([0, 0, 10], [0, 0, sign * 0.21], n, 0.5, 0.02)


def test_normal_tangential_degenerate():
    f_n, f_t, t = c.normal_tangential(np.array([0, 0, 3.0]), np.array([0, 0, 1.0]))
    assert (f_n, f_t, t) == (3.0, 0.0, None)
    with pytest.raises(SoftlabError):
        c.unit_normal([0, 0, 0])


def test_mean_distance_and_torsional_length():
    """Mean distance from the centre of a square: l(√2 + ln(1+√2))/6 (closed form of ∫r dS / l²)."""
    l = 0.1
    sq = c.rectangle_patch(l, l)
    assert c.mean_distance(sq) == pytest.approx(l * (math.sqrt(2) + math.log(1 + math.sqrt(2))) / 6, rel=1e-12)
    assert c.torsional_friction_length(0.8, sq) == pytest.approx(0.8 * 0.0382597858232106, rel=1e-12)
    # rectangle and an off-centre origin against a fine grid
    l1, l2, o = 0.12, 0.05, (0.01, -0.005)
    rect = c.rectangle_patch(l1, l2)
    n = 1000
    xs = (np.arange(n) + 0.5) / n * l1 - l1 / 2
    ys = (np.arange(n) + 0.5) / n * l2 - l2 / 2
    X, Y = np.meshgrid(xs, ys)
    assert c.mean_distance(rect, o) == pytest.approx(np.hypot(X - o[0], Y - o[1]).mean(), rel=1e-5)


def test_section_modulus():
    """W = b h² / 6 of a rectangular section (strength of materials): the smaller of l1 l2²/6, l2 l1²/6."""
    assert c.section_modulus(c.rectangle_patch(0.1, 0.06)) == pytest.approx(0.1 * 0.06**2 / 6)

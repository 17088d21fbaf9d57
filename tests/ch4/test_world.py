"""The cooperative-transport world: elastic-foundation patch, exact contact integration, friction, rigid body."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softlab_plugins.methods.cooperative_grasp.world import (
    TransportSim,
    WorldOptions,
    clip_polygon,
    detachment_angles,
    polygon_moments,
    quat_from_axis_angle,
    quat_to_matrix,
)


class ConstantHand:
    """A stand-in operator: a constant force (world) at the grasp point and a constant moment."""

    def __init__(self, force=(0.0, 0.0, 0.0), moment=(0.0, 0.0, 0.0)):
        self.F, self.M = tuple(force), tuple(moment)

    def impedance(self, sim):
        return self.F, self.M

    def after_step(self, sim, dt):
        pass


def static_sim(gap=-0.0005, tilt_x=0.0, tilt_y=0.0, **opts) -> TransportSim:
    """A box pressed on the patch by `-gap` m (negative gap = penetration), plate tilted about its x and y axes."""
    sim = TransportSim(WorldOptions(gravity=0.0, **opts))
    sim.reset(plate_gap=gap)
    q = quat_from_axis_angle([1, 0, 0], tilt_x)
    q2 = quat_from_axis_angle([0, 1, 0], tilt_y)
    # compose: R = Ry Rx
    R = quat_to_matrix(q2) @ quat_to_matrix(q)
    from scipy.spatial.transform import Rotation

    w, x, y, z = Rotation.from_matrix(R).as_quat(scalar_first=True)
    sim._qp = (w, x, y, z)
    from softlab_plugins.methods.cooperative_grasp.world import _mat9

    sim._Rp = _mat9(sim._qp)
    sim._h = 1e-3
    sim._contact()
    return sim


def test_polygon_moments_of_a_rectangle():
    """Green's-theorem moments of a 0.1 x 0.06 rectangle: A = l1 l2, ∫x² = l1³ l2 / 12 (closed form)."""
    l1, l2 = 0.1, 0.06
    rect = ((-l1 / 2, -l2 / 2), (l1 / 2, -l2 / 2), (l1 / 2, l2 / 2), (-l1 / 2, l2 / 2))
    A, Sx, Sy, Ixx, Iyy, Ixy = polygon_moments(rect)
    assert A == pytest.approx(l1 * l2)
    assert Sx == pytest.approx(0.0, abs=1e-15) and Sy == pytest.approx(0.0, abs=1e-15)
    assert Ixx == pytest.approx(l1**3 * l2 / 12)
    assert Iyy == pytest.approx(l1 * l2**3 / 12)
    assert Ixy == pytest.approx(0.0, abs=1e-15)


def test_clip_polygon_keeps_the_half_plane():
    """Clipping the unit square by x >= 0.25 leaves area 0.75 and centroid x = 0.625."""
    sq = ((0, 0), (1, 0), (1, 1), (0, 1))
    part = clip_polygon(sq, -0.25, 1.0, 0.0)
    A, Sx, *_ = polygon_moments(part)
    assert A == pytest.approx(0.75)
    assert Sx / A == pytest.approx(0.625)
    assert clip_polygon(sq, -2.0, 1.0, 0.0) == ()
    assert clip_polygon(sq, 2.0, 1.0, 0.0) == sq


def test_flat_contact_gives_the_linear_pressure_law_of_eq_4_4_and_its_coefficients():
    """A tilted flat plate pressed on the box: pressure linear in x, y (Eq. 4.4); the wrench gives it back.

    Independent derivation (docs): with the F/T load on the plate [f, m] in the
    plate frame (z outward), Eqs. 4.5-4.7 integrate to
    p = -f_z/(l1 l2) + 12 m_y x/(l1³ l2) - 12 m_x y/(l1 l2³); the thesis's
    printed Eq. 4.8 has 3 instead of 12. The corner pressures the world
    computes pointwise must match this law.
    """
    sim = static_sim(gap=-0.0008, tilt_x=0.004, tilt_y=-0.006)
    assert all(sim.in_contact), "fully pressed"
    l1, l2 = sim.o.patch.size
    f = sim.wrench_plate
    xs = np.array([-l1 / 2, l1 / 2, l1 / 2, -l1 / 2, 0.01])
    ys = np.array([-l2 / 2, -l2 / 2, l2 / 2, l2 / 2, -0.02])
    law = -f[2] / (l1 * l2) + 12 * f[4] * xs / (l1**3 * l2) - 12 * f[3] * ys / (l1 * l2**3)
    direct = sim.pressure_at(xs, ys)
    # 1e-4: the pressure acts along the box's normal, a few mrad off the plate's
    np.testing.assert_allclose(direct, law, rtol=1e-4)
    # and the printed Eq. 4.8 (coefficient 3) does not
    printed = f[2] / (l1 * l2) + 3 * f[4] * xs / (l1**3 * l2) + 3 * f[3] * ys / (l1 * l2**3)
    assert np.max(np.abs(printed - direct)) > 0.1 * np.max(np.abs(direct))


def test_partial_lift_off_is_integrated_exactly():
    """With one side lifted, the normal force equals a fine numerical integral of the pointwise pressure."""
    sim = static_sim(gap=-0.0002, tilt_y=0.01)  # 10 mrad over 10 cm: one side lifts
    assert sim.in_contact.count(True) == 2
    l1, l2 = sim.o.patch.size
    n = 400
    xs = (np.arange(n) + 0.5) / n * l1 - l1 / 2
    ys = (np.arange(n) + 0.5) / n * l2 - l2 / 2
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    numeric = sim.pressure_at(X, Y).sum() * (l1 * l2 / n**2)
    assert sim.normal_force == pytest.approx(numeric, rel=1e-3)
    assert 0 < sim.contact_area < l1 * l2
    # the plate is tilted by 10 mrad: its normal load is N cos(0.01)
    assert -sim.wrench_plate[2] == pytest.approx(sim.normal_force * math.cos(0.01), rel=1e-6)


def test_no_contact_no_force():
    sim = static_sim(gap=0.002)
    assert sim.normal_force == 0.0
    assert not any(sim.in_contact)
    np.testing.assert_array_equal(sim.wrench_plate, np.zeros(6))


def test_free_fall_follows_semi_implicit_euler():
    """Without contact or hand, y_n = -g h² n(n+1)/2 exactly for semi-implicit Euler (velocity first)."""
    sim = TransportSim(WorldOptions(initial_gap=0.05, hand_mass=0.0))
    n, h = 500, 1e-3
    y0 = sim.x_b[1]
    for _ in range(n):
        sim.step(h)
    assert sim.x_b[1] - y0 == pytest.approx(-9.81 * h * h * n * (n + 1) / 2, rel=1e-9)
    assert sim.v_b[1] == pytest.approx(-9.81 * n * h, rel=1e-9)


def test_plate_rotation_integrates_the_quaternion_exactly():
    """A commanded constant ω about z, after the lag has settled, turns the plate by ∫ω dt; |q| stays 1."""
    sim = TransportSim(WorldOptions(initial_gap=0.05, gravity=0.0, ee_time_constant=1e-9))
    sim.command_twist([0, 0, 0, 0, 0, 0.5])
    for _ in range(2000):
        sim.step(1e-3)
    R = sim.R_p
    angle = math.atan2(R[1, 0], R[0, 0])
    assert angle == pytest.approx(1.0, rel=1e-6)
    assert sum(c * c for c in sim.q_p) == pytest.approx(1.0, abs=1e-12)


def test_pressing_force_balances_the_hand_push():
    """A constant 8 N push on the far face settles at a normal force of 8 N on the patch (force balance)."""
    sim = TransportSim(WorldOptions(gravity=0.0, initial_gap=0.0))
    sim.operator = ConstantHand(force=(0.0, 0.0, -8.0))
    for _ in range(3000):
        sim.step(1e-3)
    assert sim.normal_force == pytest.approx(8.0, rel=1e-3)
    assert -sim.wrench_plate[2] == pytest.approx(8.0, rel=1e-3)
    # penetration: 8 N / (k_e A)
    k_e = sim.o.patch.foundation_modulus
    A = np.prod(sim.o.patch.size)
    depth = sim.x_p[2] - (sim.x_b[2] - sim.half[2])
    assert depth == pytest.approx(8.0 / (k_e * A), rel=2e-3)


@pytest.mark.parametrize("tangential, slides", [(4.0, False), (12.0, True)])
def test_friction_sticks_below_and_slips_above_mu_s_n(tangential, slides):
    """10 N pressing, mu_s = 1.0 (10 N capacity), mu_k = 0.9: a 4 N shear sticks, a 12 N shear slips."""
    load = tangential
    sim = TransportSim(WorldOptions(gravity=0.0, initial_gap=0.0))
    sim.operator = ConstantHand(force=(0.0, 0.0, -10.0))
    for _ in range(1000):
        sim.step(1e-3)
    x0 = sim.x_b[0]
    # the hand's moment cancels the couple of the load (at the far face) and the friction (at the near one)
    hz = sim.half[2]
    sim.operator = ConstantHand(force=(load, 0.0, -10.0), moment=(0.0, -2 * hz * load, 0.0))
    for _ in range(1000):
        sim.step(1e-3)
    moved = sim.x_b[0] - x0
    if slides:
        assert moved > 0.05  # accelerating at (12 - 9) N / m_eff for 1 s
    else:
        assert moved < 1e-3  # only the bristle's elastic deflection
        # the box drags the plate along +x with the whole load
        assert sim.wrench_plate[0] == pytest.approx(load, rel=3e-2)


def test_torsional_friction_resists_a_moment_about_the_normal():
    """A moment about the normal below the limit surface is held by the patch (the box does not spin)."""
    sim = TransportSim(WorldOptions(gravity=0.0, initial_gap=0.0))
    sim.operator = ConstantHand(force=(0.0, 0.0, -10.0))
    for _ in range(1000):
        sim.step(1e-3)
    # rho ~ 0.94 sqrt(J/A) = 0.94 * 0.1/sqrt(6) ~ 0.038 m: capacity ~ 0.38 N·m at 10 N
    sim.operator = ConstantHand(force=(0.0, 0.0, -10.0), moment=(0.0, 0.0, 0.2))
    for _ in range(1000):
        sim.step(1e-3)
    assert abs(detachment_angles(sim.R_p, sim.R_b)[0]) < 1e-3
    Rrel = sim.R_p.T @ sim.R_b
    # stuck: only the torsional bristle's elastic twist M / (k_t J), J = A (l1² + l2²) / 12
    l1, l2 = sim.o.patch.size
    k_rot = sim.o.patch.tangential_modulus * l1 * l2 * (l1**2 + l2**2) / 12
    assert abs(math.atan2(Rrel[1, 0], Rrel[0, 0])) == pytest.approx(0.2 / k_rot, rel=0.05)
    assert sim.wrench_plate[5] == pytest.approx(0.2, rel=2e-2)
    sim.operator = ConstantHand(force=(0.0, 0.0, -10.0), moment=(0.0, 0.0, 0.8))
    for _ in range(500):
        sim.step(1e-3)
    Rrel = sim.R_p.T @ sim.R_b
    assert abs(math.atan2(Rrel[1, 0], Rrel[0, 0])) > 0.05


def test_detachment_angles_signs():
    """A box tilted about the plate's y axis by +a reads (0, a); about x by +b reads (b, 0)."""
    a = 0.1
    Ry = quat_to_matrix(quat_from_axis_angle([0, 1, 0], a))
    Rx = quat_to_matrix(quat_from_axis_angle([1, 0, 0], a))
    assert detachment_angles(np.eye(3), Ry) == pytest.approx((0.0, a))
    assert detachment_angles(np.eye(3), Rx) == pytest.approx((a, 0.0))


def test_substeps_converge():
    """One or four substeps per 1 ms give the same pressed equilibrium (the 1 ms step is resolved)."""
    out = []
    for n in (1, 4):
        sim = TransportSim(WorldOptions(initial_gap=0.0, substeps=n))
        sim.operator = ConstantHand(force=(0.0, 0.5 * 9.81 * 0.5 + 0.0, -8.0))
        for _ in range(1500):
            sim.step(1e-3)
        out.append((sim.x_b.copy(), sim.wrench_plate.copy()))
    np.testing.assert_allclose(out[0][0], out[1][0], atol=2e-5)
    np.testing.assert_allclose(out[0][1], out[1][1], atol=5e-3)


@pytest.mark.parametrize("seed", range(6))
def test_corner_flags_and_contact_region_agree_with_the_pointwise_pressure(seed):
    """Random tilts, penetrations and lateral offsets (some past the box face's edge): the corner flags are
    the pointwise pressure at the corners (> 0), and the normal force is a fine numerical integral of it.

    The contact decides which half-planes cut the patch from the affine fields' extremes over the
    rectangle; this checks that screen (and the lazily computed flags) against a pointwise evaluation.
    """
    rng = np.random.default_rng(seed)
    sim = static_sim(gap=-rng.uniform(0.0001, 0.001), tilt_x=rng.uniform(-0.015, 0.015),
                     tilt_y=rng.uniform(-0.015, 0.015))
    # shift the plate along its face so that, for some seeds, the patch overhangs the face's edge
    shift = rng.uniform(-0.15, 0.15), rng.uniform(-0.1, 0.1)
    sim._xp = (sim._xp[0] + shift[0], sim._xp[1] + shift[1], sim._xp[2])
    sim._contact()
    l1, l2 = sim.o.patch.size
    corners = np.array([(-l1 / 2, -l2 / 2), (-l1 / 2, l2 / 2), (l1 / 2, -l2 / 2), (l1 / 2, l2 / 2)])
    assert sim.in_contact == [bool(p > 0) for p in sim.pressure_at(corners[:, 0], corners[:, 1])]
    n = 300
    xs = (np.arange(n) + 0.5) / n * l1 - l1 / 2
    ys = (np.arange(n) + 0.5) / n * l2 - l2 / 2
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    numeric = sim.pressure_at(X, Y).sum() * (l1 * l2 / n**2)
    assert sim.normal_force == pytest.approx(numeric, rel=5e-3, abs=1e-3)


def test_the_world_does_not_rebind_its_own_step_and_hands_the_clock_the_simulators():
    """The fast path is explicit (``stepper()``), not an instance attribute shadowing the method."""
    from softlab_plugins.methods.cooperative_grasp.world import CooperativeTransportWorld, WorldOptions

    w = CooperativeTransportWorld(WorldOptions(), seed=1)
    assert "step" not in vars(w)
    assert w.stepper() == w.sim.step  # the bound method of the simulator itself
    a = CooperativeTransportWorld(WorldOptions(), seed=1)
    b = CooperativeTransportWorld(WorldOptions(), seed=1)
    a.reset()
    b.reset()
    fast = b.stepper()
    for _ in range(200):
        a.step(1e-3)
        fast(1e-3)
    assert a.sim.t == b.sim.t and list(a.sim.wrench_plate) == list(b.sim.wrench_plate)  # same computation: bit for bit

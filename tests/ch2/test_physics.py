"""The ch. 2 dipole physics (softlab_plugins.magnetics.physics): golden values and independent checks.

Golden values are facts.md's "## Magnetics" worked example (thesis §2.2.1-2.2.2):
an electromagnet N = 1200, i = 0.41 A, S = 133 mm² (m1, at the origin) and an
N52 cylinder d = 10 mm, h = 5 mm, B_r = 1 T (m2), both along +z, m2 at
r = [25, 10, 4] mm. The independent checks need no golden number: F = -grad U
by central differences, tau from a finite rotation of m2, Newton's third law,
the balance of angular momentum and the scaling laws.
"""

import numpy as np
import pytest

from softlab.errors import SoftlabError
from softlab_plugins.magnetics import physics as ph

R_FACTS = np.array([25.0, 10.0, 4.0]) * 1e-3


def facts_pair():
    m1 = np.array([0.0, 0.0, float(ph.electromagnet_moment(1200, 0.41, 133e-6))])
    m2 = np.array([0.0, 0.0, float(ph.cylinder_moment(1.0, 10e-3, 5e-3))])
    return m1, m2


def random_pairs(rng, n):
    m1 = rng.normal(size=(n, 3))
    m2 = rng.normal(size=(n, 3))
    u = rng.normal(size=(n, 3))
    r = u / np.linalg.norm(u, axis=1, keepdims=True) * rng.uniform(5e-3, 0.2, size=(n, 1))
    return m1, m2, r


def rel(a, b):
    return np.linalg.norm(np.asarray(a) - np.asarray(b), axis=-1) / np.linalg.norm(b, axis=-1)


# -- facts.md golden values ---------------------------------------------------------------------


def test_moments_of_the_worked_example():
    """facts.md: 0.065436 A·m² (N i S) and 0.3125 A·m² ((B_r/mu0) pi d² h / 4)."""
    assert float(ph.electromagnet_moment(1200, 0.41, 133e-6)) == pytest.approx(0.065436, rel=1e-6)
    assert float(ph.cylinder_moment(1.0, 10e-3, 5e-3)) == pytest.approx(0.3125, rel=1e-6)


def test_field_force_torque_of_the_worked_example():
    m1, m2 = facts_pair()
    np.testing.assert_allclose(ph.dipole_field(m1, R_FACTS), [1.3133863e-4, 5.2535452e-5, -3.0339223e-4], rtol=1e-6)
    np.testing.assert_allclose(ph.dipole_force(m1, m2, R_FACTS), [9.1530484e-3, 3.6612194e-3, 4.7479535e-3], rtol=1e-6)
    tau = ph.dipole_torque(m1, m2, R_FACTS)
    np.testing.assert_allclose(tau[:2], [-1.6417e-5, 4.1043e-5], rtol=1e-4)  # facts.md gives 5 digits
    assert abs(tau[2]) < 1e-12 * np.linalg.norm(tau)  # both moments along z: no torque about z
    f, t = ph.dipole_wrench(m1, m2, R_FACTS)
    np.testing.assert_allclose(f, ph.dipole_force(m1, m2, R_FACTS), rtol=1e-12)
    np.testing.assert_allclose(t[:2], tau[:2], rtol=1e-12)


def test_the_worked_example_repels():
    """Side by side (r mostly in x-y), parallel z-moments repel: F has a positive component along r.

    The thesis's guidance example (§2.2.1) therefore needs the magnets facing
    each other or antiparallel; docs/ch2_magnetics.md says so.
    """
    m1, m2 = facts_pair()
    assert ph.dipole_force(m1, m2, R_FACTS) @ R_FACTS > 0
    assert ph.dipole_force(m1, -m2, R_FACTS) @ R_FACTS < 0


def test_ucore_worked_values():
    """facts.md: 1.1882289e-3 N at l_g = 8 cm, 0.48 % of a 25 g weight, lifted from l_g ≈ 5.57 mm."""
    f = float(ph.ucore_force(1200, 0.41, 1e-4, 0.08))
    assert f == pytest.approx(1.1882289e-3, rel=1e-6)
    assert f / (0.025 * 9.81) == pytest.approx(0.0048, rel=1e-2)
    gap = float(ph.ucore_lift_gap(1200, 0.41, 1e-4, 0.025))
    assert gap == pytest.approx(5.57e-3, rel=1e-3)
    assert float(ph.ucore_force(1200, 0.41, 1e-4, gap)) == pytest.approx(0.025 * 9.81, rel=1e-9)


# -- independent checks ---------------------------------------------------------------------------


def test_force_is_minus_the_gradient_of_the_energy():
    rng = np.random.default_rng(1)
    m1, m2, r = random_pairs(rng, 200)
    f = ph.dipole_force(m1, m2, r)
    grad = np.empty_like(r)
    for k in range(3):
        h = 1e-5 * np.linalg.norm(r, axis=1)
        dr = np.zeros_like(r)
        dr[:, k] = h
        grad[:, k] = (ph.dipole_energy(m1, m2, r + dr) - ph.dipole_energy(m1, m2, r - dr)) / (2 * h)
    assert rel(-grad, f).max() < 1e-6


def rotate(v, axis, angle):
    """Rodrigues' rotation of vectors v about unit axes."""
    c, s = np.cos(angle), np.sin(angle)
    return v * c + np.cross(axis, v) * s + axis * (np.sum(axis * v, axis=-1, keepdims=True)) * (1 - c)


def test_torque_is_minus_the_derivative_of_the_energy_under_a_rotation_of_m2():
    """tau·n = -dU/dθ for a rotation of m2 by θ about n (Eq. 2.5 against U = -m2·B)."""
    rng = np.random.default_rng(2)
    m1, m2, r = random_pairs(rng, 200)
    tau = ph.dipole_torque(m1, m2, r)
    for axis in np.eye(3):
        n = np.broadcast_to(axis, m2.shape)
        d = 1e-5
        du = (ph.dipole_energy(m1, rotate(m2, n, d), r) - ph.dipole_energy(m1, rotate(m2, n, -d), r)) / (2 * d)
        scale = np.linalg.norm(tau, axis=1)
        assert (np.abs(-du - tau @ axis) / scale).max() < 1e-6


def test_newtons_third_law_and_the_balance_of_angular_momentum():
    """F on 1 = -F on 2; tau1 + tau2 + r x F2 = 0 about dipole 1 (the torques alone do not cancel)."""
    rng = np.random.default_rng(3)
    m1, m2, r = random_pairs(rng, 200)
    f2 = ph.dipole_force(m1, m2, r)
    f1 = ph.dipole_force(m2, m1, -r)
    assert rel(f1, -f2).max() < 1e-9
    tau2 = ph.dipole_torque(m1, m2, r)
    tau1 = ph.dipole_torque(m2, m1, -r)
    total = tau1 + tau2 + np.cross(r, f2)
    scale = np.linalg.norm(tau2, axis=1) + np.linalg.norm(np.cross(r, f2), axis=1)
    assert (np.linalg.norm(total, axis=1) / scale).max() < 1e-9
    assert (np.linalg.norm(tau1 + tau2, axis=1) / scale).max() > 1e-3  # so the r x F term matters


def test_the_field_has_no_divergence_and_no_curl_away_from_the_dipole():
    """Maxwell in free space: div B = 0 and curl B = 0 outside the source (central differences of Eq. 2.3)."""
    rng = np.random.default_rng(7)
    m1, _, r = random_pairs(rng, 100)
    h = 1e-5 * np.linalg.norm(r, axis=1)
    jac = np.empty((len(r), 3, 3))  # jac[:, i, k] = dB_i / dx_k
    for k in range(3):
        dr = np.zeros_like(r)
        dr[:, k] = h
        jac[:, :, k] = (ph.dipole_field(m1, r + dr) - ph.dipole_field(m1, r - dr)) / (2 * h[:, None])
    scale = np.linalg.norm(jac, axis=(1, 2))
    assert (np.abs(np.trace(jac, axis1=1, axis2=2)) / scale).max() < 1e-6
    assert (np.linalg.norm(jac - np.transpose(jac, (0, 2, 1)), axis=(1, 2)) / scale).max() < 1e-6


def test_energy_is_symmetric_in_the_two_dipoles():
    rng = np.random.default_rng(4)
    m1, m2, r = random_pairs(rng, 100)
    u12 = ph.dipole_energy(m1, m2, r)
    u21 = ph.dipole_energy(m2, m1, -r)
    assert (np.abs(u12 - u21) / np.abs(u12)).max() < 1e-9


@pytest.mark.parametrize("scale", [0.5, 2.0, 3.7])
def test_scaling_laws(scale):
    """B and U go as r^-3, F as r^-4, tau as r^-3; F is bilinear in the moments."""
    rng = np.random.default_rng(5)
    m1, m2, r = random_pairs(rng, 50)
    assert rel(ph.dipole_field(m1, scale * r), scale**-3 * ph.dipole_field(m1, r)).max() < 1e-9
    assert rel(ph.dipole_force(m1, m2, scale * r), scale**-4 * ph.dipole_force(m1, m2, r)).max() < 1e-9
    assert rel(ph.dipole_torque(m1, m2, scale * r), scale**-3 * ph.dipole_torque(m1, m2, r)).max() < 1e-9
    u = ph.dipole_energy(m1, m2, r)
    assert (np.abs(ph.dipole_energy(m1, m2, scale * r) - scale**-3 * u) / np.abs(u)).max() < 1e-9
    assert rel(ph.dipole_force(scale * m1, m2, r), scale * ph.dipole_force(m1, m2, r)).max() < 1e-9
    assert rel(ph.dipole_force(m1, scale * m2, r), scale * ph.dipole_force(m1, m2, r)).max() < 1e-9


def test_textbook_cases_on_the_axis_and_the_equator():
    """On the axis B = 2k m/z³ and coaxial parallel dipoles attract with 6 k m1 m2/z⁴; on the equator B = -k m/x³."""
    k = ph.MU0 / (4 * np.pi)
    m, m2, d = 0.3, 0.07, 0.04
    np.testing.assert_allclose(ph.dipole_field([0, 0, m], [0, 0, d]), [0, 0, 2 * k * m / d**3], rtol=1e-9, atol=1e-18)
    np.testing.assert_allclose(ph.dipole_field([0, 0, m], [d, 0, 0]), [0, 0, -k * m / d**3], rtol=1e-9, atol=1e-18)
    np.testing.assert_allclose(ph.dipole_force([0, 0, m], [0, 0, m2], [0, 0, d]), [0, 0, -6 * k * m * m2 / d**4], rtol=1e-9, atol=1e-18)
    np.testing.assert_allclose(ph.dipole_force([0, 0, m], [0, 0, m2], [d, 0, 0]), [3 * k * m * m2 / d**4, 0, 0], rtol=1e-9, atol=1e-18)


def test_broadcasting_over_leading_axes():
    rng = np.random.default_rng(6)
    m1 = rng.normal(size=3)
    m2 = rng.normal(size=(4, 1, 3))
    r = rng.normal(size=(5, 3))
    f = ph.dipole_force(m1, m2, r)
    assert f.shape == (4, 5, 3)
    assert rel(f[2, 3], ph.dipole_force(m1, m2[2, 0], r[3])) < 1e-12
    assert ph.dipole_energy(m1, m2, r).shape == (4, 5)


# -- moments and the U-core -----------------------------------------------------------------------


def test_electromagnet_core_contribution_and_current_sign():
    """Eq. 2.6: the core adds (B_r/mu0) V; the coil's part and the core's follow the current's sign."""
    v = 133e-6 * 0.02
    bare = float(ph.electromagnet_moment(1200, 0.41, 133e-6))
    cored = float(ph.electromagnet_moment(1200, 0.41, 133e-6, core_br=0.49, core_volume=v))
    assert cored - bare == pytest.approx(0.49 / ph.MU0 * v, rel=1e-9)
    assert float(ph.electromagnet_moment(1200, -0.41, 133e-6, core_br=0.49, core_volume=v)) == pytest.approx(-cored, rel=1e-12)


def test_box_and_cylinder_moments_are_remanent_magnetisation_times_volume():
    assert float(ph.box_moment(1.2, 0.01, 0.02, 0.003)) == pytest.approx(1.2 / ph.MU0 * 6e-7, rel=1e-9)
    # a cylinder and a box of equal volume and grade carry the same moment (§2.4: "almost equivalent")
    d, h = 0.01, 0.005
    side = np.sqrt(np.pi * d * d / 4)
    assert float(ph.box_moment(1.0, side, side, h)) == pytest.approx(float(ph.cylinder_moment(1.0, d, h)), rel=1e-9)


def test_ucore_force_is_the_derivative_of_the_coenergy():
    """An independent derivation: reluctance 2 l_g/(mu0 A_g), co-energy W' = N² i²/(2 R), F = -dW'/dl_g at constant i."""
    n, i, a = 800, 0.7, 2e-4

    def coenergy(lg):
        return n * n * i * i / (2 * (2 * lg / (ph.MU0 * a)))

    for lg in (2e-3, 1e-2, 0.08):
        h = 1e-6 * lg
        dw = (coenergy(lg + h) - coenergy(lg - h)) / (2 * h)
        assert float(ph.ucore_force(n, i, a, lg)) == pytest.approx(abs(dw), rel=1e-6)
        # Ampère's law: the field crosses the gap twice
        assert float(ph.ucore_field(n, i, lg)) * 2 * lg == pytest.approx(ph.MU0 * n * i, rel=1e-12)


# -- funnels (Eq. 2.1) --------------------------------------------------------------------------


def test_funnel_step_is_the_argmin_of_the_energy_over_the_neighbourhood():
    m_fixed, m_moving = [0, 0, 0.3], [0, 0, 0.07]
    p = np.array([0.03, 0.01, 0.05])
    s = ph.funnel_step(p, m_moving, m_fixed, step=2e-3)
    assert s.candidates.shape == (27, 3)
    np.testing.assert_allclose(s.candidates[0], p)
    np.testing.assert_allclose(np.linalg.norm(s.candidates[1:] - p, axis=1), 2e-3, rtol=1e-12)
    brute = ph.dipole_energy(m_fixed, m_moving, s.candidates)  # the public function, independently
    np.testing.assert_allclose(s.energy, brute, rtol=1e-12)
    assert s.index == int(np.argmin(brute)) and s.index != 0


def test_a_funnel_step_goes_downhill_along_the_force():
    """The least-energy neighbour lies on the side the magnetic force (Eq. 2.4, -grad U) points to."""
    rng = np.random.default_rng(8)
    for _ in range(20):
        m_fixed, m_moving, p = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3) * 0.03
        if np.linalg.norm(p) < 0.01:
            continue
        s = ph.funnel_step(p, m_moving, m_fixed, step=1e-4)
        force = ph.dipole_force(m_fixed, m_moving, p)
        assert s.index != 0
        assert (s.next - p) @ force > 0


def test_funnel_path_descends_to_the_fixed_magnet():
    """Fig. 2.1: sequential funnels; the energy falls at every step and the path ends next to the fixed magnet."""
    m_fixed, m_moving = [0, 0, 0.3], [0, 0, 0.07]
    step, contact = 1e-3, 5e-3
    path = ph.funnel_path([0.02, -0.01, 0.04], m_moving, m_fixed, step, contact=contact)
    u = ph.dipole_energy(m_fixed, m_moving, path)
    assert len(path) > 10
    assert (np.diff(u) < 0).all()
    assert np.linalg.norm(path[-1]) < contact + step
    assert (np.linalg.norm(path, axis=1) >= contact).all()


def test_funnel_never_evaluates_the_singularity():
    """A candidate at the fixed magnet's centre is excluded (inf energy), not turned into NaN."""
    s = ph.funnel_step([0, 0, 1e-3], [0, 0, 1], [0, 0, 1], step=1e-3, contact=5e-4, directions=[[0, 0, -1], [0, 0, 1]])
    assert np.isinf(s.energy[1]) and s.energy[1] > 0
    assert not np.isnan(s.energy).any()


# -- damped dynamics (Eq. 2.2) --------------------------------------------------------------------


def test_damping_alone_decays_like_the_exact_solution():
    """F = 0: M dv/dt = -beta v gives v0 exp(-beta t / M); the implicit-damping step converges to it."""
    zero = [0.0, 0.0, 0.0]
    tr = ph.integrate_dynamics([0.1, 0, 0], [0.2, -0.1, 0.05], zero, zero, mass=0.02, damping=0.1, dt=1e-4, steps=2000)
    exact = np.array([0.2, -0.1, 0.05]) * np.exp(-0.1 / 0.02 * tr.t[-1])
    np.testing.assert_allclose(tr.v[-1], exact, rtol=1e-3)
    # the position moves by the integral of the velocity
    dist = np.array([0.2, -0.1, 0.05]) * 0.02 / 0.1 * (1 - np.exp(-0.1 / 0.02 * tr.t[-1]))
    np.testing.assert_allclose(tr.p[-1] - [0.1, 0, 0], dist, rtol=2e-3)


def test_terminal_velocity_under_a_constant_force():
    zero = [0.0, 0.0, 0.0]
    push = np.array([0.0, 0.01, 0.0])
    tr = ph.integrate_dynamics([0.1, 0, 0], zero, zero, zero, mass=0.01, damping=0.5, dt=1e-3, steps=500,
                               extra_force=lambda p, v: np.broadcast_to(push, p.shape))
    np.testing.assert_allclose(tr.v[-1], push / 0.5, rtol=1e-6, atol=1e-12)


def test_an_inertia_tensor_acts_per_axis():
    zero = [0.0, 0.0, 0.0]
    v0 = np.array([0.1, 0.1, 0.1])
    tensor = ph.integrate_dynamics([0.1, 0, 0], v0, zero, zero, mass=np.diag([0.01, 0.02, 0.04]), damping=0.1, dt=1e-3, steps=100)
    for k, mk in enumerate((0.01, 0.02, 0.04)):
        scalar = ph.integrate_dynamics([0.1, 0, 0], v0, zero, zero, mass=mk, damping=0.1, dt=1e-3, steps=100)
        assert tensor.v[-1, k] == pytest.approx(scalar.v[-1, k], rel=1e-9)


def test_attraction_ends_at_contact_on_the_contact_sphere():
    """Coaxial, parallel: the moving magnet is pulled in and stops where it meets the contact distance."""
    m_fixed, m_moving = [0, 0, 0.3125], [0, 0, 0.065436]
    tr = ph.integrate_dynamics([[0, 0, 0.03], [0.002, 0, 0.03]], [0, 0, 0], m_moving, m_fixed, mass=0.01, damping=0.05,
                               dt=1e-4, steps=20000, contact=5e-3)
    assert (tr.contact_step > 0).all()
    np.testing.assert_allclose(np.linalg.norm(tr.p[-1], axis=-1), 5e-3, rtol=1e-9)
    assert np.all(tr.v[-1] == 0)
    assert len(tr.t) == tr.contact_step.max() + 1  # it stops when every trajectory has arrived


def test_record_every_keeps_every_kth_state_and_the_last():
    zero = [0.0, 0.0, 0.0]
    args = ([0.1, 0, 0], [0.2, -0.1, 0.05], zero, zero, 0.02, 0.1, 1e-3, 25)
    full = ph.integrate_dynamics(*args)
    thin = ph.integrate_dynamics(*args, record_every=10)
    np.testing.assert_allclose(thin.t, [0.0, 0.01, 0.02, 0.025], rtol=1e-12)
    np.testing.assert_array_equal(thin.p, full.p[[0, 10, 20, 25]])
    np.testing.assert_array_equal(thin.v, full.v[[0, 10, 20, 25]])


def test_a_fast_step_through_the_magnet_is_caught():
    """A step that would jump over the fixed magnet is stopped on the contact sphere, not beyond it."""
    zero = [0.0, 0.0, 0.0]
    tr = ph.integrate_dynamics([0, 0, 0.01], [0, 0, -100.0], zero, zero, mass=1.0, damping=0.0, dt=1e-3, steps=5, contact=1e-3)
    assert tr.contact_step == 1
    np.testing.assert_allclose(tr.p[1], [0, 0, 1e-3], rtol=1e-9)


# -- input checks at the public boundary ----------------------------------------------------------


@pytest.mark.parametrize(
    "call",
    [
        lambda: ph.dipole_field([0, 0, 1], [0, 0, 0]),
        lambda: ph.dipole_force([0, 0, 1], [0, 0, 1], [[0.01, 0, 0], [0, 0, 0]]),
        lambda: ph.dipole_torque([0, 0, 1], [0, 0, 1], [0, 0, 0]),
        lambda: ph.dipole_energy([0, 0, 1], [0, 0, 1], [0, 0, 0]),
        lambda: ph.dipole_field([0, 0, np.nan], [0, 0, 1]),
        lambda: ph.dipole_force([0, 0, 1], [0, 0, 1], [0, np.inf, 1]),
        lambda: ph.dipole_field([0, 0, 1], [0, 1]),
        lambda: ph.dipole_field([0, 0, 1], "abc"),
        lambda: ph.dipole_force([0, 0, 1], [0, 0, 1], [0, 0, 1e-120]),  # overflows: an error, not inf
        lambda: ph.electromagnet_moment(-1200, 0.41, 133e-6),
        lambda: ph.electromagnet_moment(1200, np.nan, 133e-6),
        lambda: ph.electromagnet_moment(1200, 0.41, 0.0),
        lambda: ph.electromagnet_moment(1200, 0.41, 133e-6, core_br=-0.5, core_volume=1e-6),
        lambda: ph.cylinder_moment(1.0, 0.0, 5e-3),
        lambda: ph.box_moment(1.0, 0.01, -0.01, 0.01),
        lambda: ph.ucore_force(1200, 0.41, 1e-4, 0.0),
        lambda: ph.ucore_lift_gap(1200, 0.41, 1e-4, 0.0),
        lambda: ph.funnel_step([0, 0, 0.01], [0, 0, 1], [0, 0, 1], step=0.0),
        lambda: ph.funnel_step([0, 0, 0.01], [0, 0, 1], [0, 0, 1], step=1e-3, directions=[[0, 0, 0]]),
        lambda: ph.integrate_dynamics([0, 0, 1e-3], [0, 0, 0], [0, 0, 1], [0, 0, 1], 0.01, 0.1, 1e-3, 10, contact=5e-3),
        lambda: ph.integrate_dynamics([0, 0, 0.1], [0, 0, 0], [0, 0, 1], [0, 0, 1], np.diag([1.0, -1.0, 1.0]), 0.1, 1e-3, 10),
        lambda: ph.dynamics_step([0, 0, 0.1], [0, 0, 0], [0, 0, 0], 0.01, -0.1, 1e-3),
        lambda: ph.integrate_dynamics([0, 0, 0.1], [0, 0, 0], [0, 0, 1], [0, 0, 1], 0.01, 0.1, 1e-3, 10, record_every=0),
        lambda: ph.dipole_force(np.ones((2, 3)), [0, 0, 1], np.ones((3, 3))),  # leading axes do not broadcast
        lambda: ph.dipole_torque([0, 0, 1], np.ones((2, 3)), np.ones((3, 3))),
        lambda: ph.dipole_energy([0, 0, 1], np.ones((4, 3)), np.ones((3, 3))),
        lambda: ph.integrate_dynamics(np.ones((2, 3)) * 0.1, np.zeros((3, 3)), [0, 0, 1], [0, 0, 1], 0.01, 0.1, 1e-3, 10),
        lambda: ph.funnel_step([0, 0, 0.01], [0, 0, 1], [0, 0, 1], step=1e-3, fixed_at=np.zeros((2, 3))),
    ],
)
def test_bad_input_is_a_softlab_error(call):
    with pytest.raises(SoftlabError):
        call()

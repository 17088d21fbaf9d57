"""Algorithms 1 (SP) and 2 (EP) of thesis §4.3 and ξ_d = K_c e_c."""

import math

import numpy as np
import pytest

from softlab.errors import SoftlabError
from softlab_plugins.methods.cooperative_grasp import algorithms as alg
from softlab_plugins.methods.cooperative_grasp.contact import rectangle_patch, section_modulus

Z = np.array([0.0, 0.0, 1.0])
BAND = dict(f_min=5.0, f_max=25.0)


def sp(w, n=Z, mu=0.5):
    return alg.single_point(w, n, mu_s=mu, **BAND)


def ep(w, n=Z, mu=0.5, mu_t=0.02, k_mb=None, l1=0.1, l2=0.08):
    return alg.extended_patch(w, n, mu_s=mu, mu_t=mu_t, k_mb=k_mb, l1=l1, l2=l2, **BAND)


def test_normal_band():
    """Alg. 1 lines 5-11: e_n = (f_min - f_n) n below the band, (f_max - f_n) n above, 0 inside."""
    assert np.allclose(sp([0, 0, 2, 0, 0, 0]).e_f, [0, 0, 3])
    assert np.allclose(sp([0, 0, 30, 0, 0, 0]).e_f, [0, 0, -5])
    assert np.allclose(sp([0, 0, 12, 0, 0, 0]).e_f, 0)
    n = np.array([1.0, 2.0, 2.0]) / 3.0  # a tilted normal: e_n stays along it
    assert np.allclose(sp((2.0 * n).tolist() + [0, 0, 0], n).e_f, 3.0 * n)
    # the normal is normalised by the algorithm
    assert np.allclose(sp([0, 0, 2, 0, 0, 0], [0, 0, 7]).e_f, [0, 0, 3])


def test_tangential_excess_is_brought_to_the_cone_boundary():
    """e_t removes exactly the excess over μ_s f_n: f + e_t lies on the cone (Eq. 4.3)."""
    rng = np.random.default_rng(7)
    for _ in range(100):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        f = rng.uniform(6, 20) * n + rng.normal(size=3) * 8
        res = sp(list(f) + [0, 0, 0], n)
        f_n = f @ n
        tan = f - f_n * n
        e_t = res.e_f - (res.e_f @ n) * n  # e_n is along n
        if np.linalg.norm(tan) <= 0.5 * f_n:
            assert np.allclose(e_t, 0)
        else:
            new_tan = tan + e_t
            assert np.linalg.norm(new_tan) == pytest.approx(0.5 * max(f_n, 0.0), abs=1e-9)
            assert np.allclose(np.cross(new_tan, tan), 0, atol=1e-6)  # same direction t
            assert e_t @ tan < 0  # it opposes the tangential force


def test_pulling_plate_makes_the_whole_tangential_force_excess():
    res = sp([3, -4, -2, 0, 0, 0])
    assert np.allclose(res.e_f, [-3, 4, 7])  # e_n = (5 - (-2)) n, e_t = -f_tan


def test_degenerate_directions_give_no_nan():
    """t undefined (no tangential force), b undefined (no tangential moment): the terms they direct are zero."""
    for w in ([0, 0, -3, 0, 0, 0], [0, 0, 0, 0, 0, 0], [0, 0, 10, 0, 0, 0.5], [0, 0, -1, 0, 0, 0.1]):
        for res in (sp(w), ep(w)):
            assert np.all(np.isfinite(res.e_f)) and np.all(np.isfinite(res.e_m))
    res = ep([0, 0, -3, 0, 0, 0])  # lifting off as a whole: p_min < 0 but b undefined
    assert res.p_min < 0 and np.allclose(res.e_m, 0) and np.allclose(res.e_f, [0, 0, 8])


def test_sp_moment_term():
    """Alg. 1 line 18: e_m = -m_c."""
    assert np.allclose(sp([0, 0, 10, 0.3, -0.2, 0.1]).e_m, [-0.3, 0.2, -0.1])


def test_ep_tilting_term():
    """Alg. 2 lines 3-10: e_mb = -k_mb |p_min| b when a vertex pressure is not positive, 0 otherwise."""
    l1, l2, f = 0.1, 0.08, 10.0
    k_mb = section_modulus(rectangle_patch(l1, l2))
    held = ep([0, 0, f, 0.9 * f * l2 / 6, 0, 0])
    assert held.p_min > 0 and np.allclose(held.e_m, 0)
    m = np.array([0.3, -0.4, 0.0])
    res = ep([0, 0, f] + m.tolist())
    p0 = f / (l1 * l2)
    p_min = p0 - 12 * 0.4 * (l1 / 2) / (l1**3 * l2) - 12 * 0.3 * (l2 / 2) / (l1 * l2**3)
    assert res.p_min == pytest.approx(p_min)
    assert np.allclose(res.e_m, -k_mb * abs(p_min) * m / np.linalg.norm(m))
    assert np.allclose(ep([0, 0, f] + m.tolist(), k_mb=2e-4).e_m, -2e-4 * abs(p_min) * m / 0.5)


def test_ep_torsion_acts_either_way():
    """Alg. 2 lines 11-15 on |m_z|: the thesis's test m_cz < μ_t f_n would never correct a negative torsion."""
    f = 10.0
    for mz in (0.35, -0.35):
        res = ep([0, 0, f, 0, 0, mz])
        assert res.e_m[2] == pytest.approx(-math.copysign(0.35 - 0.02 * f, mz))
    assert np.allclose(ep([0, 0, f, 0, 0, -0.19]).e_m, 0)


def test_torsion_limit_uses_f_n_along_the_normal():
    """μ_t f_n with f_n = f·n (Alg. 2), not f_cz (§4.3.2 text): they differ for a tilted normal."""
    n = np.array([0.0, 0.6, 0.8])
    f = 10 * n  # f_n = 10, f_cz = 8
    m = 0.19 * n  # torsion 0.19 < 0.02*10 = 0.2 but > 0.02*8
    assert np.allclose(ep(list(f) + list(m), n).e_m, 0)  # μ_t f_cz = 0.16 would have corrected
    res = ep(list(f) + list(0.21 * n), n)
    assert np.allclose(res.e_m, -(0.21 - 0.2) * n)


def reflect(w, e, M):
    """Mirror a wrench or a correction: forces are vectors, moments pseudovectors (× det M)."""
    d = np.linalg.det(M)
    return np.concatenate([M @ w[:3], d * (M @ w[3:])]), None if e is None else np.concatenate([M @ e[:3], d * (M @ e[3:])])


def test_sp_correction_mirrors_under_any_reflection():
    rng = np.random.default_rng(11)
    for _ in range(100):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        w = np.concatenate([rng.uniform(-5, 30) * n + rng.normal(size=3) * 10, rng.normal(size=3)])
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        M = np.eye(3) - 2 * np.outer(u, u)  # Householder reflection
        e = sp(w, n).e_c
        w2, e2 = reflect(w, e, M)
        assert np.allclose(sp(w2, M @ n).e_c, e2, atol=1e-12)


def test_ep_correction_mirrors_under_the_patch_symmetries():
    """Reflections x→-x, y→-y and the half turn about z map the rectangle onto itself: the correction follows."""
    rng = np.random.default_rng(12)
    mats = [np.diag([-1, 1, 1.0]), np.diag([1, -1, 1.0]), np.diag([-1, -1, 1.0])]
    for _ in range(200):
        w = np.concatenate([rng.normal(size=2) * 8, [rng.uniform(-5, 30)], rng.normal(size=3) * 0.5])
        res = ep(w)
        for M in mats:
            w2, e2 = reflect(w, res.e_c, M)
            res2 = ep(w2)
            assert np.allclose(res2.e_c, e2, atol=1e-12)
            assert res2.p_min == pytest.approx(res.p_min)


def test_square_quarter_turn():
    rng = np.random.default_rng(13)
    R = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    for _ in range(100):
        w = np.concatenate([rng.normal(size=2) * 8, [rng.uniform(0, 30)], rng.normal(size=3) * 0.5])
        e = ep(w, l1=0.1, l2=0.1).e_c
        w2, e2 = reflect(w, e, R)
        assert np.allclose(ep(w2, l1=0.1, l2=0.1).e_c, e2, atol=1e-12)


def test_corrections_restore_an_elastic_contact():
    """Closed loop on a linear elastic contact (plate-on-object wrench = stiffness × plate displacement):
    integrating ξ_d = K_c e_c brings f_n into the band, f into the cone, the pressure positive and the
    torsion within μ_t f_n. With the printed signs of e_t and e_mz the same loop runs away."""
    l1, l2 = 0.1, 0.08
    stiff = np.array([3000.0, 3000.0, 5000.0, 8.0, 6.0, 2.0])  # N/m, N·m/rad
    x0 = np.array([0.004, -0.003, 0.0008, 0.05, -0.04, 0.3])  # displaced plate: slipping, tilting, twisting

    def run(printed: bool):
        x = x0.copy()
        for _ in range(4000):
            w = stiff * x
            res = ep(w, l1=l1, l2=l2)
            e_f, e_m = res.e_f.copy(), res.e_m.copy()
            if printed:  # e_t and e_mz along the force and torsion, as Alg. 1 line 15 / Alg. 2 line 14 print them
                e_n = (e_f @ Z) * Z
                e_f = e_n - (e_f - e_n)
                e_m[2] = -e_m[2]
            x = x + 1e-3 * np.concatenate([0.02 * e_f, 2.0 * e_m])
        return stiff * x, ep(stiff * x, l1=l1, l2=l2)

    w, res = run(printed=False)
    assert 5.0 - 1e-6 <= res.f_n <= 25.0 + 1e-6
    assert res.f_t <= 0.5 * res.f_n + 1e-6
    assert res.p_min > -1e-6
    assert abs(res.m_n) <= 0.02 * res.f_n + 1e-6
    w_bad, res_bad = run(printed=True)
    assert res_bad.f_t > 10 * res.f_n or abs(res_bad.m_n) > 10 * 0.02 * res.f_n


def test_reference_twist():
    """ξ_d = K_c e_c, K_c = diag[K_f, K_m] (§4.3)."""
    e = np.array([1.0, -2, 3, 0.1, 0.2, -0.3])
    assert np.allclose(alg.reference_twist(e, 0.01, 0.5), [0.01, -0.02, 0.03, 0.05, 0.1, -0.15])
    assert np.allclose(alg.reference_twist(e, [1, 2, 3], [1, 1, 2])[:3], [1, -4, 9])


def test_effective_friction_and_bad_values():
    """μ = c μ' with c ∈ (0, 1] (§4.3.1 footnote 2)."""
    assert alg.effective_friction(0.8, 0.5) == pytest.approx(0.4)
    for bad in (0.0, 1.2, -0.1, math.nan):
        with pytest.raises(SoftlabError):
            alg.effective_friction(0.8, bad)
    with pytest.raises(SoftlabError, match="below"):
        alg.single_point([0] * 6, Z, 10, 10, 0.5)
    with pytest.raises(SoftlabError):
        alg.single_point([0] * 6, Z, 5, 25, 0.0)
    with pytest.raises(SoftlabError):
        alg.single_point([0] * 5, Z, 5, 25, 0.5)
    with pytest.raises(SoftlabError):
        alg.extended_patch([0] * 6, Z, 5, 25, 0.5, -0.01, l1=0.1, l2=0.1)
    with pytest.raises(SoftlabError):
        alg.extended_patch([0] * 6, Z, 5, 25, 0.5, 0.01, l1=0.1, l2=0.0)


def test_ep_kernel_has_alg_1s_force_correction():
    """Alg. 2 line 2: e_f is Alg. 1's. The EP kernel computes it inline (hot path); it must equal the SP
    kernel's for random wrenches, normals and bands, including pulling and band-crossing cases."""
    rng = np.random.default_rng(4)
    ginv, verts = alg.patch_kernel_data(rectangle_patch(0.1, 0.08))
    for _ in range(500):
        f = rng.normal(size=3) * rng.choice([0.5, 5.0, 40.0])
        m = rng.normal(size=3) * 0.3
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        f_min = rng.uniform(1, 10)
        f_max = f_min + rng.uniform(1, 20)
        mu_s = rng.uniform(0.1, 1.0)
        sp = alg._sp_kernel(*f, *m, *n, f_min, f_max, mu_s)
        ep = alg._ep_kernel(*f, *m, *n, f_min, f_max, mu_s, 0.01, 1e-4, ginv, verts)
        assert ep[:3] == sp[:3] and ep[6:9] == sp[6:9]

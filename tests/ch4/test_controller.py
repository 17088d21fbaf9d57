"""The cooperative-grasp ForceController step (thesis Fig. 4.3) and its ControllerOptions."""

import math

import numpy as np
import pytest
from pydantic import ValidationError

from softlab.errors import DeviceFault, SoftlabError
from softlab_plugins.methods.cooperative_grasp import algorithms as alg
from softlab_plugins.methods.cooperative_grasp.controller import (
    ControllerOptions,
    TARGET_MARGIN,
    ForceController,
    options_from,
    steady_state_gain,
)

Z = np.array([0.0, 0.0, 1.0])


@pytest.mark.parametrize(
    "bad",
    [
        {"f_min": 10, "f_max": 10},
        {"f_min": 30, "f_max": 25},
        {"f_min": 0},
        {"mu_s": 0},
        {"mu_s": -0.3},
        {"mu_t": 0},
        {"patch": (0.1, 0.0)},
        {"patch": (-0.1, 0.1)},
        {"rate_hz": 0},
        {"c_s": 0},
        {"c_s": 1.2},
        {"c_t": 0},
        {"c_t": 1.01},
        {"k_f": 0},
        {"max_linear_velocity": -1},
        {"polygon": [[0, 0], [1, 0], [0.2, 0.2], [0, 1]]},
        {"unknown_field": 1},
    ],
)
def test_options_refuse_bad_values(bad):
    with pytest.raises(ValidationError):
        ControllerOptions(**bad)
    with pytest.raises(SoftlabError):
        options_from(**bad)


def test_options_error_names_the_field():
    with pytest.raises(ValidationError) as info:
        ControllerOptions(c_s=1.5)
    assert info.value.errors()[0]["loc"] == ("c_s",)
    # every problem at once, each at its key, so `softlab validate` can point at the line
    with pytest.raises(ValidationError) as info:
        ControllerOptions(f_min=30, patch=(0.1, -0.1), mu_s=0)
    assert {e["loc"] for e in info.value.errors()} == {("f_max",), ("patch",), ("mu_s",)}


def test_effective_values():
    """μ = c μ' (§4.3.1 footnote 2); default μ'_t = μ'_s × mean radius; default k_mb = l³/6 for the square."""
    o = ControllerOptions(mu_s=0.8, c_s=0.5, c_t=0.5, patch=(0.1, 0.1))
    eff = o.effective()
    assert eff["mu_s"] == pytest.approx(0.4)
    assert eff["mu_t"] == pytest.approx(0.5 * 0.8 * 0.1 * (math.sqrt(2) + math.log(1 + math.sqrt(2))) / 6)
    assert eff["k_mb"] == pytest.approx(0.1**3 / 6)


def test_filter_gain_is_the_riccati_solution():
    """The gain iterated with filterpy equals the steady-state Kalman gain from scipy's discrete Riccati solver."""
    from filterpy.common import Q_discrete_white_noise
    from scipy.linalg import solve_discrete_are

    dt, r, q = 1e-3, 0.05, 3000.0
    F = np.array([[1, dt], [0, 1.0]])
    H = np.array([[1.0, 0.0]])
    Q = Q_discrete_white_noise(2, dt, q * q)
    P = solve_discrete_are(F.T, H.T, Q, np.array([[r * r]]))
    K = P @ H.T / (H @ P @ H.T + r * r)
    assert np.allclose(steady_state_gain(dt, r, q), K[:, 0], rtol=1e-8)


def make(method="ep", **kw):
    return ForceController(ControllerOptions(**kw), method, rate_hz=1000)


def test_tracks_a_ramp_without_lag_and_reduces_noise():
    """A constant-velocity (alpha-beta) filter follows a ramp with zero steady-state error and attenuates white noise."""
    c = make()
    for i in range(3000):
        c.step([0, 0, -(5.0 + 10.0 * i * 1e-3), 0, 0, 0], Z)
    assert c.last.wrench[2] == pytest.approx(5.0 + 10.0 * 2999e-3, abs=1e-6)
    rng = np.random.default_rng(3)
    c = make()
    noise = rng.normal(scale=0.05, size=(4000, 6))
    out = []
    for row in noise:
        c.step(row + [0, 0, -10, 0, 0, 0], Z)
        out.append(c.last.wrench[2])
    assert np.std(out[500:]) < 0.7 * np.std(noise[500:, 2])


def test_tare_and_conventions():
    c = make()
    bias = np.array([0.3, -0.2, 1.5, 0.01, 0.02, -0.01])
    c.tare(bias)
    c.step(bias + [0, 0, -12, 0, 0, 0], Z)
    assert np.allclose(c.last.wrench, [0, 0, 12, 0, 0, 0])  # load on the plate -(-12 N) is a 12 N push
    c2 = make(wrench_convention="plate_on_object")
    c2.step([0, 0, 12, 0, 0, 0], Z)
    assert np.allclose(c2.last.wrench, [0, 0, 12, 0, 0, 0])
    with pytest.raises(SoftlabError):
        c.tare([0, 0, 0])


def run_const(c, wrench, n=3000, normal=Z):
    tw = None
    for i in range(n):
        tw = c.step(wrench, normal, stamp=i * 1e-3)
    return tw


def test_converges_to_the_reference_twist_within_limits():
    """Held input → the smoothed twist reaches ξ_d = K_c e_c (§4.3) when it is within the norm bounds."""
    o = ControllerOptions()
    c = ForceController(o, "ep", 1000)
    w = [0.5, 0.3, -3.0, 0.01, 0.0, 0.0]  # load on plate: a light 3 N push
    tw = run_const(c, w)
    e = alg.extended_patch(-np.array(w), Z, o.f_min, o.f_max, **o.effective(), l1=0.1, l2=0.1).e_c
    xi = alg.reference_twist(e, o.k_f, o.k_m_ep)
    assert np.linalg.norm(xi[:3]) < o.max_linear_velocity
    assert np.allclose(tw, xi, atol=1e-9)
    assert np.allclose(c.last.e_c, e) and np.allclose(c.last.xi_d, xi)


def test_sp_and_ep_use_their_own_moment_gains():
    w = [0, 0, -10, 0.2, 0, 0]  # tilting moment beyond the kern of the 10 cm plate
    sp = run_const(make("sp", k_m_sp=0.3), w)
    ep = run_const(make("ep", k_m_ep=1.0), w)
    assert sp[3] == pytest.approx(0.3 * 0.2)  # e_m = -m_c, m_c = -0.2
    o = ControllerOptions()
    p_min = 10 / 0.01 - 6 * 0.2 / (0.1 * 0.01)
    assert ep[3] == pytest.approx(1.0 * o.effective()["k_mb"] * abs(p_min))


def norms(v, dt=1e-3):
    v = np.asarray(v)
    acc = np.diff(v, axis=0) / dt
    jerk = np.diff(acc, axis=0) / dt
    return [np.linalg.norm(x[:, lo : lo + 3], axis=1) for x in (v, acc, jerk) for lo in (0, 3)]


def test_straight_changes_meet_the_norm_limits_exactly():
    """From rest to a saturated target, then the reverse: v, a and jerk stay within their norm bounds."""
    o = ControllerOptions()
    c = ForceController(o, "ep", 1000)
    d = np.array([0.3, -0.5, 0.8])  # oblique, so per-axis limits alone would allow √3 times the norm
    vs = []
    for k, sign in enumerate((1.0, -1.0)):
        w = np.concatenate([sign * 80 * d, sign * 2 * d[::-1]])
        for i in range(1500):
            vs.append(c.step(w, Z, stamp=(k * 1500 + i) * 1e-3))
    vl, va, al, aa, jl, ja = norms(vs)
    assert vl.max() <= o.max_linear_velocity * TARGET_MARGIN * (1 + 1e-9)
    assert vl.max() >= o.max_linear_velocity * TARGET_MARGIN * (1 - 1e-9)  # saturates on the bound
    assert va.max() <= o.max_angular_velocity * (1 + 1e-9)
    assert al.max() <= o.max_linear_acceleration * (1 + 1e-6)
    assert aa.max() <= o.max_angular_acceleration * (1 + 1e-6)
    assert jl.max() <= o.max_linear_jerk * (1 + 1e-6)
    assert ja.max() <= o.max_angular_jerk * (1 + 1e-6)
    assert al.max() > 0.99 * o.max_linear_acceleration  # the limit is reached, not just respected
    assert c.clip_count == 0


def test_direction_changes_keep_the_velocity_bound_hard():
    """Targets jumping between directions: |v| never exceeds its bound; acceleration stays within 10 %
    of its norm bound and jerk within its bound except in the rare cycles where the norm clip acts."""
    o = ControllerOptions()
    c = ForceController(o, "ep", 1000)
    rng = np.random.default_rng(5)
    vs, clips, i = [], [], 0
    for _ in range(10):
        w = np.concatenate([rng.normal(size=3) * 60, rng.normal(size=3) * 3])
        for _ in range(300):
            vs.append(c.step(w, Z, stamp=i * 1e-3))
            clips.append(c.clip_count)
            i += 1
    vl, va, al, aa, jl, ja = norms(vs)
    assert vl.max() <= o.max_linear_velocity * (1 + 1e-12)
    assert va.max() <= o.max_angular_velocity * (1 + 1e-12)
    assert al.max() <= 1.10 * o.max_linear_acceleration
    assert aa.max() <= 1.10 * o.max_angular_acceleration
    clipped = np.diff(np.asarray(clips), prepend=0) > 0
    near_clip = clipped[2:] | clipped[1:-1] | clipped[:-2]  # jerk k spans velocity samples k..k+2
    assert clipped.mean() < 0.01
    assert jl[~near_clip].max() <= o.max_linear_jerk * 1.05
    assert ja[~near_clip].max() <= o.max_angular_jerk * 1.05


def test_mirrored_input_gives_mirrored_twist():
    """Reflecting the wrench sequence through the x = 0 plane reflects the commanded twist (moments are pseudovectors)."""
    M = np.diag([-1.0, 1, 1])
    rng = np.random.default_rng(8)
    a, b = make(), make()
    for i in range(1500):
        w = np.concatenate([rng.normal(size=3) * 5 + [0, 0, -12], rng.normal(size=3) * 0.3])
        w2 = np.concatenate([M @ w[:3], -(M @ w[3:])])
        ta = a.step(w, Z, stamp=i * 1e-3)
        tb = b.step(w2, Z, stamp=i * 1e-3)
        assert np.allclose(tb, np.concatenate([M @ ta[:3], -(M @ ta[3:])]), atol=1e-12)


def test_stale_data_faults_then_zero_twist():
    c = make()
    w = [0, 0, -2, 0, 0, 0]
    for i in range(200):
        c.step(w, Z, stamp=i * 1e-3)
    assert np.linalg.norm(c.last.twist) > 0
    for k in range(c.options.stale_cycles - 1):
        c.step(w, Z, stamp=0.199)  # repeated timestamp
    with pytest.raises(DeviceFault) as info:
        c.step(w, Z, stamp=0.199)
    assert info.value.kind == "stale"
    assert c.faulted
    assert np.all(c.step(w, Z, stamp=0.5) == 0)
    c.reset()
    assert not c.faulted
    assert np.linalg.norm(run_const(c, w, n=50)) > 0


def test_non_finite_sample_is_a_fault_not_a_nan_command():
    c = make()
    for i in range(10):
        c.step([0, 0, -2, 0, 0, 0], Z, stamp=i * 1e-3)
    with pytest.raises(DeviceFault):
        c.step([0, 0, float("nan"), 0, 0, 0], Z, stamp=0.02)
    assert np.all(c.step([0, 0, -2, 0, 0, 0], Z, stamp=0.03) == 0)
    assert np.all(c.last.twist == 0)
    c.reset()
    assert np.all(np.isfinite(run_const(c, [0, 0, -2, 0, 0, 0], n=20)))


def test_zero_normal_is_a_fault():
    c = make()
    with pytest.raises(DeviceFault):
        c.step([0] * 6, [0, 0, 0])
    assert np.all(c.step([0] * 6, Z) == 0)


def test_bad_method():
    with pytest.raises(SoftlabError):
        ForceController(ControllerOptions(), "xx")


def test_sensitivity_following_needs_force_gain():
    """Lumped elastic contact: the tangential force needed to follow the person's transport at speed v is
    about μ_s f_n + v/k_f, so a higher K_f keeps the force inside the true cone for longer (less slip time)."""
    from softlab_plugins.methods.cooperative_grasp.sensitivity import simulate

    slow = simulate(ControllerOptions(k_f=0.0125), "ep", seconds=3.0)
    fast = simulate(ControllerOptions(k_f=0.05), "ep", seconds=3.0)
    assert fast["t_slip"] < slow["t_slip"]
    assert slow["t_band"] == fast["t_band"] == 0.0
    sp = simulate(ControllerOptions(), "sp", seconds=3.0)
    assert sp["v_peak"] <= ControllerOptions().max_linear_velocity


def test_ruckig_synchronisation_failure_is_survived():
    """A state on which ruckig 0.19's time synchronisation fails with the direction-scaled limits (seen in a
    sweep): the step retries with unscaled limits instead of raising, and stays within the velocity bound."""
    c = make()
    v = [1.673164659999555e-05, 0.1575904584704397, 0, 0.07063280152549749, -4.59461231137091e-05, 0.003390267460900283]
    a = [-0.005576092470608602, -0.09974459532368371, 0, -2.909671403927601, 0.001188801084612588, -0.1396598190868419]
    c._v, c._a = list(v), list(a)
    c._inp.current_velocity, c._inp.current_acceleration = v, a
    tw = c._smooth((-0.0004446085718129991, 0.1526836397072764, 0, 0, 0, 0))
    assert np.all(np.isfinite(tw)) and np.linalg.norm(tw[:3]) <= c.options.max_linear_velocity
    assert abs(tw[1] - v[1]) <= c.options.max_linear_acceleration * 1e-3 * 1.01


def test_float_step_equals_the_array_step_and_the_normal_is_never_stale():
    """``step_floats`` (the method's 1 kHz form) gives ``step``'s twist; a normal passed as tuples, switched
    between two directions, gives what a controller fed fresh arrays gives (its unit vector is cached per tuple)."""
    rng = np.random.default_rng(11)
    a, b = make(), make()
    n1, n2 = (0.0, 0.0, 2.0), (0.0, 0.6, 0.8)
    for i in range(600):
        w = np.concatenate([rng.normal(size=3) * 4 + [0, 0, -10], rng.normal(size=3) * 0.2])
        normal = n1 if (i // 50) % 2 == 0 else n2
        ta = a.step(w, np.array(normal), stamp=i * 1e-3)
        tb = b.step_floats(w.tolist(), normal, stamp=i * 1e-3)
        assert type(tb) is tuple and len(tb) == 6
        np.testing.assert_array_equal(ta, np.array(tb))
        np.testing.assert_array_equal(a.last.twist, ta)
        np.testing.assert_array_equal(b.last.wrench, a.last.wrench)
    assert isinstance(a.last.e_c, np.ndarray) and a.last.e_c.shape == (6,)


def test_reset_clears_ruckigs_unused_target_position(monkeypatch):
    """ruckig's InputParameter constructor leaves target_position unset; the velocity interface ignores it, but
    ruckig compares whole inputs to decide whether to recompute, and a NaN never equals itself. Garbage there
    made trials differ from run to run (the pinned ch. 4 digest, about one run in fifteen). reset() zeroes it,
    so a poisoned one changes nothing (without the zeroing, 196 of these 600 twists differ)."""
    monkeypatch.setenv("SOFTLAB_CH4_KERNEL", "reference")  # the wheel's InputParameter (the compiled one: its C++)

    def twists(poison: bool) -> list:
        c = ForceController(ControllerOptions(), "ep", rate_hz=1000)
        if poison:
            c._inp.target_position = [math.nan] * 6
            c.reset()
        out = []
        for k in range(600):  # at rest, then a constant push: ruckig continues a trajectory or recomputes it
            w = (0.0,) * 6 if k < 300 else (0.3, 0.0, 6.0, 0.0, 0.0, 0.0)
            out.append(tuple(c.step_floats(w, (0.0, 0.0, 1.0), k * 1e-3 + 1.0)))
        return out

    assert twists(True) == twists(False)

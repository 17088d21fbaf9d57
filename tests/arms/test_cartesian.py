"""Straight Cartesian moves (softlab_plugins.arms.cartesian): the time law, its limits, the brake, the path check."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softlab_plugins.arms.cartesian import CartesianLimits, CartesianMove, check_path, quat_angle, slerp
from softlab_plugins.arms.chain import Chain, base_transform, load_spec

DOWN = np.array([0.0, 0.0, 1.0, 0.0])


def sampled(move, dt=1e-3):
    t = np.arange(0.0, move.end_time + dt, dt)
    P = np.array([move.at(x)[0] for x in t])
    return t, P


@pytest.mark.parametrize("delta", [[0.3, 0.0, 0.0], [0.1, -0.2, 0.05], [0.0, 0.0, -0.02]])
def test_the_norm_limits_hold_in_every_direction(delta):
    lim = CartesianLimits(speed=0.2, acceleration=1.0, jerk=10.0)
    move = CartesianMove([0, 0, 0.3], DOWN, np.add([0, 0, 0.3], delta), DOWN, lim)
    t, P = sampled(move)
    v = np.linalg.norm(np.diff(P, axis=0), axis=1) / 1e-3
    a = np.abs(np.diff(v)) / 1e-3
    assert v.max() <= 0.2 * 1.001
    assert a.max() <= 1.0 * 1.01  # finite differences of a jerk-limited law at 1 ms: well inside 1 %
    np.testing.assert_allclose(P[-1], np.add([0, 0, 0.3], delta), atol=1e-12)


def test_a_lower_speed_is_taken_and_a_higher_one_capped():
    lim = CartesianLimits(speed=0.2)
    slow = CartesianMove([0, 0, 0], DOWN, [0.2, 0, 0], DOWN, lim, speed=0.03)
    capped = CartesianMove([0, 0, 0], DOWN, [0.2, 0, 0], DOWN, lim, speed=5.0)
    full = CartesianMove([0, 0, 0], DOWN, [0.2, 0, 0], DOWN, lim)
    assert slow.duration > 0.2 / 0.03
    assert capped.duration == full.duration


def test_a_pure_rotation_follows_the_angular_limits():
    lim = CartesianLimits(angular_speed=0.5)
    q1 = np.array([math.cos(0.5), 0, 0, math.sin(0.5)])  # 1 rad about z
    move = CartesianMove([0, 0, 0.3], [1, 0, 0, 0], [0, 0, 0.3], q1, lim)
    t = np.arange(0.0, move.duration, 1e-3)
    ang = np.array([quat_angle(np.array([1.0, 0, 0, 0]), move.at(x)[1]) for x in t])
    assert (np.diff(ang) / 1e-3).max() <= 0.5 * 1.001
    assert move.duration > 1.0 / 0.5


def test_ruckig_boundary_profile_is_planned():
    # 2 cm at 0.1 m/s, 1 m/s², 10 m/s³: phase limits 5, 50, 500 to within rounding, where ruckig 0.19
    # fails with "error in step 1" unless the jerk is eased
    move = CartesianMove([0, 0, 0], DOWN, [0.0, 0.0, -0.02], DOWN, CartesianLimits(0.1, 1.0, 10.0))
    assert 0.39 < move.duration < 0.41
    np.testing.assert_allclose(move.at(move.duration)[0], [0, 0, -0.02], atol=1e-12)


def test_brake_stops_on_the_path_within_the_limits():
    lim = CartesianLimits(speed=0.2, acceleration=1.0, jerk=10.0)
    move = CartesianMove([0, 0, 0.3], DOWN, [0.3, 0.0, 0.3], DOWN, lim)
    tb = move.duration / 2
    before = move.at(tb)[0]
    move.brake(tb)
    move.brake(tb + 0.01)  # idempotent
    assert move.end_time < move.duration
    t, P = sampled(move)
    stop = P[-1]
    assert before[0] < stop[0] < 0.3
    np.testing.assert_allclose(stop[1:], [0.0, 0.3], atol=1e-12)
    v = np.linalg.norm(np.diff(P, axis=0), axis=1) / 1e-3
    assert v.max() <= 0.2 * 1.001 and v[-1] < 1e-4  # a jerk-limited stop: the last ms moves ~ j dt³/6
    assert abs(move.phase(move.end_time + 1.0)[1]) < 1e-12


def test_slerp_takes_the_short_way():
    q0 = np.array([1.0, 0, 0, 0])
    q1 = -np.array([math.cos(0.2), 0, 0, math.sin(0.2)])  # 0.4 rad about z, written as its negative
    mid = slerp(q0, q1, 0.5)
    assert abs(quat_angle(q0, mid) - 0.2) < 1e-12


def test_path_check_samples_every_centimetre_and_warm_starts():
    chain = Chain(load_spec("sawyer"), base_transform([-0.6, 0, 0], 0.0))
    p0, q0 = chain.pose(chain.home)
    move = CartesianMove(p0, q0, p0 + [0.0, 0.0, -0.1], q0, CartesianLimits())
    Q, us, why = check_path(chain, move, chain.home)
    assert why is None and len(us) == 11
    assert np.abs(np.diff(Q, axis=0)).max() < 0.35
    for q, u in zip(Q, us):
        assert np.linalg.norm(chain.pose(q)[0] - move.at_phase(u)[0]) < 2e-5

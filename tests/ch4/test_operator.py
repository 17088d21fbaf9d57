"""The virtual operator: minimum-jerk paths, seeded participants, learning, and no dependence on the controller."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softlab.api import ParticipantState, TrialSpec
from softlab_plugins.methods.cooperative_grasp.operator import TaskPath, min_jerk, operator_params
from softlab_plugins.methods.cooperative_grasp.world import CooperativeTransportWorld, WorldOptions


def spec(i: int, controller: str, phase: str = "training") -> TrialSpec:
    return TrialSpec(index=i, phase=phase, participant="P01", levels={"controller": controller},
                     codes={"controller": "A" if controller == "ep" else "B"}, seed=100 + i)


def participant(seed=7, skill="naive", history=()) -> ParticipantState:
    return ParticipantState(id="P01", kind="virtual", seed=seed, model={"skill": skill}, completed=tuple(history))


def test_min_jerk_profile():
    """s = 10τ³ − 15τ⁴ + 6τ⁵ (Flash & Hogan): s(0)=0, s(½)=½, s(1)=1, peak speed 15/8 at τ = ½."""
    assert min_jerk(0.0) == (0.0, 0.0)
    assert min_jerk(0.5)[0] == pytest.approx(0.5)
    assert min_jerk(0.5)[1] == pytest.approx(15 / 8)
    assert min_jerk(1.0) == (pytest.approx(1.0), pytest.approx(0.0))
    assert min_jerk(1.7)[0] == pytest.approx(1.0)


def test_parameters_are_a_pure_function_of_seed_and_history():
    a = operator_params(participant(seed=7))
    b = operator_params(participant(seed=7))
    c = operator_params(participant(seed=8))
    assert a == b
    assert a != c


def test_operator_is_identical_under_sp_and_ep():
    """Same participant, same number of completed trials: the controller of this or past trials changes nothing."""
    h1 = [spec(0, "sp"), spec(1, "ep")]
    h2 = [spec(0, "ep"), spec(1, "sp")]
    assert operator_params(participant(history=h1)) == operator_params(participant(history=h2))
    # and through the world, for an SP trial and an EP trial
    task = TaskPath(start=(0, 0, 0.055), displacement=(0.47, -0.27, 0.0), rotation=math.radians(35))
    worlds = []
    for ctrl in ("sp", "ep"):
        w = CooperativeTransportWorld(WorldOptions(box={"size": [0.365, 0.34, 0.11], "mass": 0.4}), seed=1)
        w.reset(spec(2, ctrl), participant(history=h1), task=task, start=task.start)
        worlds.append(w)
    assert worlds[0].params == worlds[1].params
    np.testing.assert_array_equal(worlds[0].operator.K, worlds[1].operator.K)
    assert worlds[0].operator.duration == worlds[1].operator.duration


def test_practice_makes_the_operator_faster_and_more_precise():
    """Learning with completed trials: speed up, tolerance and noise down, monotonically (whatever the controller)."""
    params = [operator_params(participant(history=[spec(i, "sp" if i % 2 else "ep") for i in range(k)]))
              for k in range(6)]
    speeds = [p.speed for p in params]
    assert all(b > a for a, b in zip(speeds, speeds[1:]))
    assert all(b.tolerance < a.tolerance for a, b in zip(params, params[1:]))
    assert all(b.noise_force < a.noise_force for a, b in zip(params, params[1:]))


def test_skilled_operators_differ_less_than_naive_ones():
    """Across 40 seeded participants the relative spread of every drawn parameter is smaller when skilled."""
    for attr in ("speed", "tolerance", "noise_force", "push"):
        sk = np.array([getattr(operator_params(participant(seed=s, skill="skilled")), attr) for s in range(40)])
        nv = np.array([getattr(operator_params(participant(seed=s, skill="naive")), attr) for s in range(40)])
        assert sk.std() / sk.mean() < nv.std() / nv.mean(), attr


def test_skilled_is_faster_and_tighter_than_naive_on_average():
    sk = [operator_params(participant(seed=s, skill="skilled")) for s in range(30)]
    nv = [operator_params(participant(seed=s, skill="naive")) for s in range(30)]
    assert np.mean([p.speed for p in sk]) > np.mean([p.speed for p in nv])
    assert np.mean([p.tolerance for p in sk]) < np.mean([p.tolerance for p in nv])


def test_unknown_skill_is_refused():
    with pytest.raises(ValueError, match="skill"):
        operator_params(participant(skill="expert"))


def test_operator_leads_the_box_along_its_path_and_ends():
    """A held plate (no robot motion) still lets the operator start after contact; the reference follows min-jerk."""
    task = TaskPath(start=(0, 0, 0.075), displacement=(0.0, 0.0, 0.0))
    w = CooperativeTransportWorld(WorldOptions(), seed=0)
    p = participant(skill="skilled")
    w.reset(spec(0, "ep"), p, task=task, start=task.start)
    op = w.operator
    for _ in range(1500):
        w.step(1e-3)
    assert op.started
    assert op.t_start == pytest.approx(0.0 + op.p.reaction + 0.0, abs=0.2)  # contact at once: gap closes fast
    for _ in range(int((op.duration + op.p.settle_max + 1.0) * 1000)):
        w.step(1e-3)
        if op.done:
            break
    assert op.done

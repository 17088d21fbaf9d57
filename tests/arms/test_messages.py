"""The real arms' message checks under hostile input (property-based, short by default; long with -m fuzz
--hypothesis-profile=fuzz): a joint state, a MoveIt reply or an action result is a value or MalformedMessage /
DeviceFault, never another exception."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from softlab.errors import DeviceFault
from softlab_plugins.arms.chain import load_spec
from softlab_plugins.arms.ros_arm import joints_from_message
from softlab_plugins.rosbridge import MalformedMessage

pytestmark = pytest.mark.fuzz
SHORT = settings(deadline=None, max_examples=300, suppress_health_check=[HealthCheck.too_slow])
SPEC = load_spec("sawyer")

SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8))
JSONISH = st.recursive(SCALARS, lambda c: st.one_of(st.lists(c, max_size=9),
                                                    st.dictionaries(st.text(max_size=8), c, max_size=5)),
                       max_leaves=30)


@st.composite
def joint_states(draw):
    names = draw(st.one_of(st.just(SPEC.names), st.permutations(SPEC.names), st.lists(
        st.sampled_from(SPEC.names + ["head_pan", "x"]), max_size=9), JSONISH))
    n = len(names) if isinstance(names, list) else draw(st.integers(0, 9))
    pos = draw(st.one_of(st.lists(st.one_of(st.floats(-5, 5), SCALARS), min_size=n, max_size=n), JSONISH))
    msg = {"name": names, "position": pos}
    return draw(st.one_of(st.just(msg), JSONISH))


@SHORT
@given(joint_states())
def test_a_joint_state_is_a_configuration_none_or_malformed(msg):
    try:
        q = joints_from_message(msg, SPEC.names, SPEC.lower, SPEC.upper)
    except MalformedMessage:
        return
    if q is not None:
        assert q.shape == (7,) and np.isfinite(q).all()
        assert ((q >= SPEC.lower - 0.1) & (q <= SPEC.upper + 0.1)).all()


@SHORT
@given(JSONISH, st.one_of(JSONISH, st.floats(-2, 2)))
def test_a_cartesian_path_reply_is_a_trajectory_an_outcome_or_a_fault(solution, fraction):
    from softlab_plugins.arms.chain import Chain
    from softlab_plugins.arms.lbr_iiwa import IiwaMoveIt, IiwaOptions

    arm = object.__new__(IiwaMoveIt)  # the parser alone: no connection
    arm.chain, arm.o, arm.device = Chain(load_spec("lbr_iiwa14")), IiwaOptions(), "lbr_iiwa"
    arm.names = arm.o.real.joint_names
    values = {"fraction": fraction, "error_code": {"val": 1}, "solution": solution}
    try:
        frac, code, Q = arm._trajectory(values)
    except DeviceFault as exc:
        assert exc.kind == "connection"
        return
    assert np.isfinite(Q).all() and Q.shape[1] == 7


@SHORT
@given(JSONISH)
def test_an_action_result_is_taken_ignored_or_malformed(msg):
    from softlab_plugins.arms.lbr_iiwa import IiwaMoveIt, IiwaOptions

    arm = object.__new__(IiwaMoveIt)
    arm.o, arm._goal, arm._aborted, arm.last_result = IiwaOptions(), "g1", None, None
    try:
        arm._on_op({"op": "publish", "topic": "/execute_trajectory/result", "msg": msg})
    except MalformedMessage:
        return
    assert arm._goal in ("g1", None)


def test_the_fuzzers_reach_a_valid_state():
    q = joints_from_message(json.loads(json.dumps({"name": SPEC.names, "position": SPEC.home.tolist()})),
                            SPEC.names, SPEC.lower, SPEC.upper)
    np.testing.assert_allclose(q, SPEC.home)

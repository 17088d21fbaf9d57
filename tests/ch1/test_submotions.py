"""§1.1.2's two sub-motions in the SoftHand model: i) open → pre-shape, i)+ii) the whole closure, ii) pre-shape → closed.

The thesis (from its ref. [20]) compares i) with i)+ii); docs/ch1_closure_signature.md
reports the same comparison in the model. These tests keep those numbers honest
(loose bounds: the model is not tuned to the thesis, the docs quote the values).
"""

import numpy as np
import pytest

from softlab_plugins.methods.closure_signature.model import closure_signature, line_angle
from softlab_plugins.methods.closure_signature.simulate import simulate_closure


@pytest.fixture(scope="module")
def motions():
    ii = simulate_closure("pisa_iit_softhand", "precision", "left")
    whole = simulate_closure("pisa_iit_softhand", "precision", "left", start=0.0)
    # the end of motion i): the frame where the whole closure passes closest to the settled pre-shape
    gap = np.linalg.norm(whole.trajectories - ii.trajectories[0], axis=2).max(axis=1)
    k = int(np.argmin(gap))
    return ii, whole, k, gap[k]


def test_the_whole_closure_passes_through_the_pre_shape(motions):
    """Splitting i)+ii) at the pre-shape is well defined: the closure from open passes within 1 mm of it."""
    _, whole, k, gap = motions
    assert gap < 1e-3
    assert 0 < k < len(whole.t) - 1
    assert k == 57  # the docs' `--frames 1:58` (TRC frames count from 1)


def test_motion_i_against_the_whole_closure(motions):
    """The thesis's comparison (i vs i+ii) in the model: the direction changes by about 34°, o_h by about 38 mm."""
    ii, whole, k, _ = motions
    i = closure_signature(whole.trajectories[: k + 1])
    assert np.degrees(line_angle(i.v_cs, whole.cs.v_cs)) == pytest.approx(34.1, abs=2.0)
    assert 1e3 * np.linalg.norm(i.o_h - whole.cs.o_h) == pytest.approx(37.7, abs=3.0)
    np.testing.assert_allclose(i.v_cs, [0.750, 0.660, 0.049], atol=0.02)
    # ii) against i)+ii): a different comparison, not the thesis's
    assert np.degrees(line_angle(ii.cs.v_cs, whole.cs.v_cs)) == pytest.approx(56.4, abs=2.0)
    assert np.degrees(line_angle(i.v_cs, [0.74, 0.67, -0.01])) < 10.0

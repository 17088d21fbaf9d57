"""The hand models: published SoftHand numbers, the adaptive synergy's equilibrium, the RBO lumped model."""

import numpy as np
import pytest

from softlab.hardware.interfaces import Hand
from softlab.plugins import PluginManager
from softlab_plugins.hands.pisa_iit_softhand import model as sh
from softlab_plugins.hands.rbo_hand2 import model as rbo
from softlab_plugins.methods.closure_signature.model import line_angle
from softlab_plugins.methods.closure_signature.simhand import FreeSpaceWorld, MujocoHand
from softlab_plugins.methods.closure_signature.simulate import model_file, simulate_closure


@pytest.mark.parametrize("hand,side,text", [
    ("pisa_iit_softhand", "right", lambda: sh.mjcf("right")),
    ("pisa_iit_softhand", "left", lambda: sh.mjcf("left")),
    ("rbo_hand2", "right", rbo.mjcf),
])
def test_committed_mjcf_files_match_their_generators(hand, side, text):
    assert model_file(hand, side).read_text() == text(), "run `softlab cs models` and commit devices/hands"


def qpos(h, joint):
    return h.data.qpos[h.model.joint(joint).qposadr[0]]


def test_softhand_synergy_weights_and_bases_are_the_published_ones():
    """facts.md (pisa-iit-soft-hand URDF): synergy weights and finger bases."""
    h = MujocoHand("pisa_iit_softhand", "right")
    m = h.model
    import mujoco
    coefs = {}
    t = m.tendon("synergy")
    adr, num = m.tendon_adr[t.id], m.tendon_num[t.id]
    for k in range(adr, adr + num):
        coefs[mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, m.wrap_objid[k])] = m.wrap_prm[k]
    assert coefs["thumb_abd"] == 1.3 and coefs["thumb_inner_a"] == 1.3 and coefs["thumb_outer_b"] == 1.0
    assert coefs["index_abd"] == -0.2 and "middle_abd" not in coefs and coefs["little_abd"] == 0.4
    assert coefs["ring_middle_a"] == 1.0
    # URDF index base (-3.3, 19.5, 93.7) mm -> wrist frame (93.7, 19.5, 3.3) mm
    assert np.allclose(m.body("index_knuckle").pos, [0.0937, 0.0195, 0.0033])
    assert np.allclose(m.body("thumb_base").pos, [0.0553, 0.0296, -0.00567])
    assert len(sh.JOINTS) == 19


def test_adaptive_synergy_free_space_equilibrium():
    """τ_q = Rᵀτ_m − E q = 0 in free space ⇒ q = R τ_m / E (facts.md): with τ_m = σ E π/4,
    every joint settles at w_i σ π/4 while nothing touches."""
    h = MujocoHand("pisa_iit_softhand", "right")
    h.set_closure(0.3)
    h.step(1.5)
    assert h.data.ncon == 0
    q0 = 0.3 * np.pi / 4
    for joint, w in [("index_inner_a", 1), ("ring_outer_b", 1), ("thumb_abd", 1.3), ("thumb_inner_b", 1.3),
                     ("index_abd", -0.2), ("little_abd", 0.4), ("middle_abd", 0.0)]:
        assert qpos(h, joint) == pytest.approx(w * q0, abs=1e-6), joint
    assert h.closure() == pytest.approx(0.3, abs=1e-6)


def test_softhand_flexions_stop_at_their_limits():
    h = MujocoHand("pisa_iit_softhand", "right")
    h.set_closure(1.0)
    h.step(2.0)
    q = [qpos(h, f"{f}_{j}_{ab}") for f in sh.FINGERS for j in ("inner", "middle", "outer") for ab in "ab"]
    assert max(q) <= np.pi / 4 + 0.02  # limits are soft constraints in MuJoCo


def test_rbo_finger_bends_as_its_lumped_model_in_free_space():
    """Lumped PneuFlex: q_i = c p / k_i per hinge (model docstring); the tip bends most (the spiral)."""
    h = MujocoHand("rbo_hand2")
    u = np.zeros(7)
    u[1] = 0.2  # index at 16 kPa
    h.set_closure(u)
    h.step(2.0)
    q = np.array([qpos(h, f"index_j{i}") for i in range(rbo.SEGMENTS)])
    expect = 0.2 * rbo.P_FINGER * rbo.LEVER / (rbo.K_FINGER * np.array(rbo.GRADING))
    assert np.allclose(q, expect, rtol=1e-3)
    assert np.all(np.diff(q) > 0)


def test_rbo_valve_delays_postpone_the_little_finger():
    h = MujocoHand("rbo_hand2", delays=rbo.DELAYS)
    h.set_closure(1.0)
    h.step(0.15)
    ctrl = dict(zip(h.actuators, h.data.ctrl))
    assert ctrl["thumb"] == 1.0 and ctrl["index"] == 1.0 and ctrl["little"] == 0.0
    h.step(0.1)
    assert dict(zip(h.actuators, h.data.ctrl))["little"] == 1.0
    h.safe_state()
    assert not h.data.ctrl.any()


def test_hand_plugins_are_registered_and_meet_the_hand_protocol():
    pm = PluginManager()
    world = FreeSpaceWorld()
    for name in ("pisa_iit_softhand", "rbo_hand2"):
        reg = pm.get("hand", name)
        dev = reg.cls.build(reg.cls.Options(), "sim", world, "hand")
        assert isinstance(dev, Hand)
    world.step(0.01)
    assert all(d.t == pytest.approx(0.01) for d in world.devices)
    assert "hand_free_space" in pm.registry("world").names()


def test_left_softhand_is_the_mirror_image_of_the_right():
    """The thesis's left-hand frame has y away from the thumb: the mirror of the right hand in y."""
    right = simulate_closure("pisa_iit_softhand", "precision", "right")
    left = simulate_closure("pisa_iit_softhand", "precision", "left")
    mirror = np.array([1, -1, 1])
    assert line_angle(left.cs.v_cs, right.cs.v_cs * mirror) < 1e-6
    assert np.allclose(left.cs.o_h, right.cs.o_h * mirror, atol=1e-9)


def test_simulated_closures_settle_and_give_a_cs():
    r = simulate_closure("rbo_hand2", "lateral_pinch")
    assert r.settled and r.cs.n_points == 4 and not r.cs.planar
    assert r.cs.eigenvalues[0] < 1  # a closure shrinks the points along its CS
    assert set(r.comparison) >= {"angle_deg", "o_h_distance_mm"}
    p = simulate_closure("pisa_iit_softhand", "precision", "left")
    assert p.cs.points == ("thumb_tip", "thumb_proximal", "index_tip", "index_middle")


def test_repeating_a_command_does_not_restart_the_valve_delay():
    h = MujocoHand("rbo_hand2", delays=rbo.DELAYS)
    for _ in range(25):  # a 100 Hz loop repeating the same command for 0.25 s
        h.set_closure(1.0)
        h.step(0.01)
    assert dict(zip(h.actuators, h.data.ctrl))["little"] == 1.0
    assert len(h._pending) == 0

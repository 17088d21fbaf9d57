"""The ch. 2 simulations (RBO Hand 2 in MuJoCo with dipole wrenches): protocols validate and run headless,
and the physics says what it must: no current, no pull; the pull reaches the target; a reversed current
turns adduction into repulsion; the thesis's comb stays on the table while a 5 mm gap lifts it."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from softlab.engine.campaign import apply_overrides
from softlab.engine.runner import run_protocol
from softlab.errors import ProtocolError
from softlab.protocol.loader import load_protocol
from softlab.store.read import read_store

ROOT = Path(__file__).resolve().parents[2]
PROTOCOLS = sorted((ROOT / "protocols").glob("ch2_*.yaml"))


@pytest.fixture
def pm():
    from softlab.plugins import PluginManager, set_plugin_manager
    import softlab_plugins.methods.magnetic_actuation.plugin as magnetic

    m = PluginManager(load_entry_points=False)
    m.add(magnetic, name="magnetic_actuation")
    set_plugin_manager(m)
    yield m
    set_plugin_manager(None)


def _run(pm, tmp_path, name, overrides=None):
    text = (ROOT / "protocols" / name).read_text()
    p = tmp_path / name
    p.write_text(apply_overrides(text, overrides or {}))
    store = tmp_path / "s.sqlite"
    run_id = run_protocol(p, store=store, pm=pm)
    r = read_store(store)
    return r, run_id, r.trials(run_id)


def test_there_are_the_four_protocols():
    assert {p.name for p in PROTOCOLS} >= {"ch2_guidance.yaml", "ch2_noncontact.yaml", "ch2_doa.yaml",
                                           "ch2_design_sweep.yaml"}


@pytest.mark.parametrize("path", PROTOCOLS, ids=lambda p: p.name)
def test_protocols_validate(pm, path):
    loaded = load_protocol(path, pm=pm)
    assert loaded.protocol.method.plugin in ("magnetic_actuation", "magnetic_design_sweep")


def test_bad_levels_are_located_problems(pm, tmp_path):
    text = (ROOT / "protocols/ch2_guidance.yaml").read_text()
    p = tmp_path / "bad.yaml"
    p.write_text(apply_overrides(text, {"variables.current.levels": [0.41, 50],
                                        "variables.scenario.levels": ["guidance", "flying"]}))
    with pytest.raises(ProtocolError) as err:
        load_protocol(p, pm=pm)
    msg = str(err.value)
    assert "variables.current.levels[1]" in msg and "less than or equal to 20" in msg
    assert "variables.scenario.levels[1]" in msg and "'flying'" in msg
    p.write_text(apply_overrides(text, {"variables.current.levels": [0.41, float("nan")]}))
    with pytest.raises(ProtocolError, match=r"variables\.current\.levels\[1\]"):  # NaN is an input, not a value
        load_protocol(p, pm=pm)


def test_guidance_pulls_the_tip_only_with_the_current_on(pm, tmp_path):
    r, run_id, t = _run(pm, tmp_path, "ch2_guidance.yaml")
    rows = {(x["level.scenario"], x["level.current"]): x for _, x in t.iterrows()}
    off, on = rows[("guidance", 0.0)], rows[("guidance", 0.41)]
    # the thesis's displacement |[25, 10, 4]| = 27.2 mm between the resting tip and the target
    assert off["m.initial_distance_mm"] == pytest.approx(np.linalg.norm([25, 10, 4]), abs=0.3)
    # no current: the tip stays where it rests (no pull, the finger is still)
    assert abs(off["m.final_distance_mm"] - off["m.initial_distance_mm"]) < 0.5 and not off["success"]
    # on: the tip closes the gap to contact (9 mm capsule + 5 mm target = 14 mm between centres)
    assert on["success"] and on["m.final_distance_mm"] < 16.0
    assert on["m.moment_em"] == pytest.approx(0.065436, rel=1e-6)  # facts.md: N i S
    assert on["m.moment_pm"] == pytest.approx(0.3125, rel=1e-6)
    # the mug handle: missed without the pull, hooked with it
    assert not rows[("mug_handle", 0.0)]["success"] and rows[("mug_handle", 0.41)]["success"]
    # the trajectory stream: the force on the tip points at the target while the tip moves there
    s = r.stream(run_id, "trajectory", index=int(on["index"]))
    p1 = s[["p1_x", "p1_y", "p1_z"]].to_numpy()
    p2 = s[["p2_x", "p2_y", "p2_z"]].to_numpy()
    f = s[["f_x", "f_y", "f_z"]].to_numpy()
    # (row 0 is before the first step: no force computed yet)
    assert np.einsum("ij,ij->i", f[1:6], p2[1:6] - p1[1:6]).min() > 0
    assert np.all(np.isfinite(s.to_numpy()))
    s_off = r.stream(run_id, "trajectory", index=int(off["index"]))
    assert np.abs(s_off[["f_x", "f_y", "f_z"]].to_numpy()).max() == 0.0


def test_reversing_one_current_turns_attraction_into_repulsion(pm, tmp_path):
    over = {"variables.core_length_mm.levels": [10], "variables.scenario.levels": ["adduction", "abduction"],
            "method.options.duration_s": 1.5}
    r, run_id, t = _run(pm, tmp_path, "ch2_doa.yaml", over)
    rows = {x["level.scenario"]: x for _, x in t.iterrows()}
    add, abd = rows["adduction"], rows["abduction"]
    assert add["m.initial_distance_mm"] == pytest.approx(28.0, abs=0.5)
    assert add["success"] and add["m.final_distance_mm"] < 20.0  # to contact (2 x 9 mm capsules)
    assert abd["m.max_distance_mm"] > abd["m.initial_distance_mm"] + 5.0  # the fingertips separate
    for row, sign in ((add, 1.0), (abd, -1.0)):  # force on the index along index -> middle: + attract, - repel
        s = r.stream(run_id, "trajectory", index=int(row["index"]))
        first = s.iloc[1]  # row 0 is before the first step
        towards = np.array([first.p2_x - first.p1_x, first.p2_y - first.p1_y, first.p2_z - first.p1_z])
        assert sign * float(np.dot([first.f_x, first.f_y, first.f_z], towards)) > 0


def test_the_thesis_comb_stays_down_and_a_short_gap_lifts_it(pm, tmp_path):
    r, run_id, t = _run(pm, tmp_path, "ch2_noncontact.yaml", {"method.options.duration_s": 0.6})
    rows = {(x["level.force_model"], x["level.gap_mm"]): x for _, x in t.iterrows()}
    far = rows[("ucore", 80)]
    # facts.md: 1.1882289e-3 N at 8 cm, 0.48 % of the 25 g weight; lifts from 5.57 mm
    assert far["m.force_start_mN"] == pytest.approx(1.1882289, rel=1e-6)
    assert far["m.weight_ratio"] == pytest.approx(1.1882289e-3 / (0.025 * 9.81), rel=1e-6)
    assert far["m.lift_gap_mm"] == pytest.approx(5.57, abs=0.01)
    # the current that would lift it at 8 cm: the force goes as i², so i x sqrt(weight / force)
    assert far["m.lift_current_a"] == pytest.approx(0.41 / np.sqrt(far["m.weight_ratio"]), rel=1e-9)
    assert not far["success"] and abs(far["m.lift_mm"]) < 0.5
    dip = rows[("dipole", 80)]
    # coaxial dipoles 81.5 mm apart (80 mm gap + half the comb): F = 3 mu0 m1 m2 / (2 pi r^4), upwards
    f = 6e-7 * 0.065436 * 0.3125 / 0.0815 ** 4
    assert dip["m.force_start_mN"] == pytest.approx(f * 1e3, rel=1e-6)
    assert dip["m.lift_current_a"] == pytest.approx(0.41 * 0.025 * 9.81 / f, rel=1e-6)
    assert not dip["success"]
    assert rows[("ucore", 5)]["success"] and rows[("dipole", 5)]["success"]


def test_damped_fingertip_dynamics_only_lose_energy():
    """Eq. 2.2 as the design sweep integrates it: kinetic + elastic + magnetic energy never grows."""
    from softlab_plugins.magnetics.physics import dipole_energy, integrate_dynamics
    from softlab_plugins.methods.magnetic_actuation.sweep import fingertip_model

    tip = fingertip_model("index", 4.0)
    k = np.asarray(tip["stiffness"])
    p0 = np.array([-0.030, -0.008, -0.003])  # 31 mm from the target: pulled, but held by the finger's spring
    m_tip, m_target = np.array([0.02, 0, 0]), np.array([0.3125, 0, 0])
    tr = integrate_dynamics(p0, np.zeros(3), m_tip, m_target, tip["mass"], tip["damping"], 2e-4, 8000,
                            contact=0.014, extra_force=lambda p, v: -k * (p - p0))
    assert tr.contact_step == -1  # it settles short of the target (an equilibrium, not a contact)
    e = (0.5 * tip["mass"] * np.einsum("ij,ij->i", tr.v, tr.v) + 0.5 * np.einsum("j,ij->i", k, (tr.p - p0) ** 2)
         + dipole_energy(m_target, m_tip, tr.p))
    assert np.ptp(tr.p[:, 0]) > 1e-4  # it moved
    assert np.all(np.diff(e) <= 1e-6 * np.ptp(e))
    assert e[-1] < e[0]


def test_per_step_pair_wrench_is_the_physics_packages():
    """The simulation's float path for one pair equals Eqs. 2.3-2.4 as softlab_plugins.magnetics computes them."""
    from softlab_plugins.magnetics.physics import dipole_field, dipole_force
    from softlab_plugins.methods.magnetic_actuation.sim import pair_wrench

    rng = np.random.default_rng(5)
    for _ in range(50):
        m1, m2 = rng.normal(0, 0.3, 3), rng.normal(0, 0.3, 3)
        r = rng.normal(0, 0.05, 3)
        r *= max(1.0, 0.006 / np.linalg.norm(r))  # beyond the 5 mm floor
        f, b1, b2 = pair_wrench(m1.tolist(), m2.tolist(), r.tolist())
        scale = np.linalg.norm(dipole_force(m1, m2, r))
        np.testing.assert_allclose(f, dipole_force(m1, m2, r), rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(b1, dipole_field(m1, r), rtol=0, atol=1e-9 * np.linalg.norm(dipole_field(m1, r)))
        np.testing.assert_allclose(b2, dipole_field(m2, -r), rtol=0, atol=1e-9 * np.linalg.norm(dipole_field(m2, -r)))


def test_moments_rotate_with_their_bodies():
    from softlab_plugins.methods.magnetic_actuation.sim import Dipole, MagneticHandSim, SceneSpec, settle

    sim = MagneticHandSim(SceneSpec(lateral_fingers=("index",),
                                    dipoles=[Dipole("em", "index_seg5", (0.0, 0.0, -0.07), site="index_tip"),
                                             Dipole("em2", "middle_seg5", (0.0, 0.07, 0.0), site="middle_tip")]))
    sim.scale[:] = 0.0
    _, m_open = sim.dipole_state()
    sim.set_pressure({"index": 40})
    settle(sim)
    pos, m_bent = sim.dipole_state()
    R = sim.body_frame("index_seg5")
    np.testing.assert_allclose(m_open, 0.0)  # switched off
    sim.scale[:] = 1.0
    pos, m_bent = sim.dipole_state()
    np.testing.assert_allclose(m_bent[0], R @ [0.0, 0.0, -0.07], atol=1e-12)
    assert np.degrees(np.arccos(-m_bent[0][2] / 0.07)) > 30  # the bent finger turned its coil's axis
    np.testing.assert_allclose(pos[0], sim.site_pos("index_tip"))

"""The ch. 2 dipole physics against magpylib (a test-only dependency), and where the dipole approximation holds.

magpylib computes the same point-dipole field with its own code (and its own
CODATA mu0, 1.3e-10 away from 4 pi 1e-7) and the force by finite differences
of its field; its Cylinder magnet has the exact field of a finite, uniformly
magnetised cylinder, against which the dipole of the same moment is an
approximation that improves as (d / r)² (§2.4: it "holds ... as long as they
are not too close"). docs/ch2_magnetics.md quotes the table this file checks.
"""

import numpy as np
import pytest

from softlab_plugins.magnetics import physics as ph

magpylib = pytest.importorskip("magpylib")

N52 = dict(br=1.0, diameter=10e-3, height=5e-3)  # the thesis's N52 cylinder (facts.md)


def rel(a, b):
    return np.linalg.norm(np.asarray(a) - np.asarray(b), axis=-1) / np.linalg.norm(b, axis=-1)


def test_field_force_torque_agree_with_magpylib_dipoles():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(11)
    n = 500
    m1 = rng.normal(size=3)
    m2 = np.array([0.0, 0.0, 0.3])
    u = rng.normal(size=(n, 3))
    r = u / np.linalg.norm(u, axis=1, keepdims=True) * rng.uniform(0.01, 0.1, size=(n, 1))
    rot = Rotation.random(n, random_state=rng)
    src = magpylib.misc.Dipole(moment=m1)
    tgt = magpylib.misc.Dipole(moment=m2, position=r, orientation=rot)
    m2_world = rot.apply(m2)
    assert rel(src.getB(r), ph.dipole_field(m1, r)).max() < 1e-8
    force, torque = magpylib.getFT(src, tgt, eps=1e-7)
    assert rel(force, ph.dipole_force(m1, m2_world, r)).max() < 1e-8
    assert rel(torque, ph.dipole_torque(m1, m2_world, r)).max() < 1e-8


def test_the_worked_example_agrees_with_magpylib():
    """facts.md: magpylib's Dipole and getFT agree with the worked example (here to 1e-8)."""
    m1 = np.array([0.0, 0.0, float(ph.electromagnet_moment(1200, 0.41, 133e-6))])
    m2 = np.array([0.0, 0.0, float(ph.cylinder_moment(**N52))])
    r = np.array([25.0, 10.0, 4.0]) * 1e-3
    force, torque = magpylib.getFT(magpylib.misc.Dipole(moment=m1), magpylib.misc.Dipole(moment=m2, position=r), eps=1e-7)
    assert rel(force, ph.dipole_force(m1, m2, r)) < 1e-8
    assert rel(torque, ph.dipole_torque(m1, m2, r)) < 1e-8


def test_far_fields_of_a_cylinder_and_a_block_give_their_moments():
    """Far away, magpylib's finite magnets look like dipoles of (B_r/mu0) V: cylinder_moment and box_moment."""
    cyl = magpylib.magnet.Cylinder(dimension=(N52["diameter"], N52["height"]), polarization=(0, 0, N52["br"]))
    box = magpylib.magnet.Cuboid(dimension=(0.01, 0.02, 0.004), polarization=(0, 0, 1.3))
    far = np.array([[0.3, 0.2, 0.9], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    m_cyl = [0, 0, float(ph.cylinder_moment(**N52))]
    m_box = [0, 0, float(ph.box_moment(1.3, 0.01, 0.02, 0.004))]
    assert rel(cyl.getB(far), ph.dipole_field(m_cyl, far)).max() < 1e-4
    assert rel(box.getB(far), ph.dipole_field(m_box, far)).max() < 1e-3


DIRECTIONS = {"axis": [0, 0, 1], "equator": [1, 0, 0], "45°": [1, 0, 1]}
DISTANCES = np.array([1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 7.0, 10.0])  # in diameters


def dipole_error_table():
    """Relative error of the dipole field, and of the force on a small dipole, against the finite N52 cylinder."""
    d = N52["diameter"]
    cyl = magpylib.magnet.Cylinder(dimension=(d, N52["height"]), polarization=(0, 0, N52["br"]))
    m = [0, 0, float(ph.cylinder_moment(**N52))]
    probe = [0, 0, float(ph.electromagnet_moment(1200, 0.41, 133e-6))]
    out = {}
    for name, u in DIRECTIONS.items():
        u = np.array(u, float) / np.linalg.norm(u)
        pts = DISTANCES[:, None] * d * u
        eb = rel(ph.dipole_field(m, pts), cyl.getB(pts))
        f_exact, _ = magpylib.getFT(cyl, magpylib.misc.Dipole(moment=probe, position=pts), eps=1e-7)
        ef = rel(ph.dipole_force(m, probe, pts), f_exact)
        out[name] = (eb, ef)
    return out


def test_where_the_dipole_approximation_holds(capsys):
    """Field within 5 % beyond 2.5 diameters, force within 5 % beyond 3 diameters, in every direction; error ∝ (d/r)²."""
    table = dipole_error_table()
    with capsys.disabled():
        print("\ndipole vs finite N52 cylinder (d 10 mm, h 5 mm): relative error of B | of F on a dipole")
        print("   r/d  " + "  ".join(f"{name:>17}" for name in table))
        for k, dist in enumerate(DISTANCES):
            print(f"  {dist:4.1f}  " + "  ".join(f"{100 * eb[k]:7.2f} | {100 * ef[k]:6.2f} %" for eb, ef in table.values()))
    for name, (eb, ef) in table.items():
        assert (eb[DISTANCES >= 2.5] < 0.05).all(), name
        assert (ef[DISTANCES >= 3.0] < 0.05).all(), name
        assert (np.diff(eb[DISTANCES >= 1.5]) < 0).all(), name  # it improves as the distance grows
        # the leading correction is the octupole: the error falls as (d/r)^2 (quadrupole vanishes by symmetry)
        assert eb[DISTANCES == 5.0][0] / eb[DISTANCES == 10.0][0] == pytest.approx(4.0, rel=0.05), name
    assert table["axis"][0][DISTANCES == 1.0][0] > 0.2  # at one diameter the dipole is off by more than 20 %

"""The compiled substep (ch4_kernel.c) against the pure-Python reference, bit for bit.

Bit for bit is possible here: the C is the reference's operations in the same
order, compiled without -ffast-math and with -ffp-contract=off, and both call
the same libm for sqrt, sin and cos (no BLAS on this path). The runs below
go through every branch of the contact: the whole patch pressing, the patch
clipped by lift-off and by the face's edge, no contact at all, stick and
slip.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from softlab.errors import SoftlabError
from softlab_plugins.methods.cooperative_grasp import fast_kernel as fk
from softlab_plugins.methods.cooperative_grasp.world import TransportSim, WorldOptions

pytestmark = pytest.mark.skipif(fk._compiler() is None, reason="no C compiler to build the kernel")

STATE = ("_xb", "_vb", "_wb", "_qb", "_Rb", "_xp", "_vp", "_wp", "_qp", "_Rp", "_z", "slipping", "t",
         "normal_force", "contact_area", "_wrench")


def _sim(monkeypatch, kernel: str, **opts) -> TransportSim:
    monkeypatch.setenv(fk.ENV, kernel)
    sim = TransportSim(WorldOptions(**opts))
    assert sim.kernel == kernel
    return sim


class Hand:
    """An operator stand-in whose force depends on the box's state (as the virtual operator's impedance)."""

    def __init__(self, gains):
        self.k = gains

    def impedance(self, sim):
        (x0, x1, x2), (v0, v1, v2) = sim._xb, sim._vb
        k0, k1, k2, push = self.k
        r2, r5, r8 = sim._Rb[2], sim._Rb[5], sim._Rb[8]
        F = (-k0 * x0 - 3.0 * v0 - push * r2, -k1 * x1 - 3.0 * v1 - push * r5 + 4.0,
             -k2 * (x2 - 0.07) - 3.0 * v2 - push * r8)
        return F, (0.01 * math.sin(sim.t * 7.0), -0.02 * v0, 0.003)

    def after_step(self, sim, dt):
        self.k = (self.k[0], self.k[1], self.k[2], self.k[3] * 0.9995)


def _assert_same(a: TransportSim, b: TransportSim, step: int) -> None:
    for name in STATE:
        assert getattr(a, name) == getattr(b, name), (name, step)
    assert a.in_contact == b.in_contact, step


@pytest.mark.parametrize("substeps", [1, 3])
def test_random_twists_give_the_reference_state_bit_for_bit(monkeypatch, substeps):
    """Seeded random twists and hand gains, press, slide past the face's edge, lift off: every step equal."""
    rng = np.random.default_rng(17 + substeps)
    ref = _sim(monkeypatch, "reference", substeps=substeps, initial_gap=0.001)
    fast = _sim(monkeypatch, "fast", substeps=substeps, initial_gap=0.001)
    gains = (float(rng.uniform(20, 60)), float(rng.uniform(20, 60)), float(rng.uniform(20, 60)), 12.0)
    ref.operator, fast.operator = Hand(gains), Hand(gains)
    seen = set()
    full = ref._rect_moments[0]  # the whole patch's area, as the contact computes it
    twist = np.zeros(6)
    for k in range(4000):
        if k % 200 == 0:  # a new random twist every 0.2 s: pushes, slides, twists and pulls away
            twist = np.concatenate([rng.normal(0.0, 0.08, 3), rng.normal(0.0, 0.6, 3)])
            if k % 800 == 0:
                twist[2] = 0.05  # towards the box: contact again
        ref.command_twist(twist)
        fast.command_twist(twist)
        ref.step(1e-3)
        fast.step(1e-3)
        _assert_same(ref, fast, k)
        A = ref.contact_area
        seen.add("none" if A == 0.0 else "whole" if A == full else "clipped")
        seen.add("slip" if ref.slipping else "stick")
    assert seen >= {"none", "whole", "clipped", "slip", "stick"}, seen


def test_a_reference_contact_between_steps_is_seen_by_the_fast_kernel(monkeypatch):
    """A caller may evaluate the (Python) contact between steps: it moves the bristle, and the next fast step
    starts from the state it left, as the reference does."""
    ref = _sim(monkeypatch, "reference", initial_gap=0.0)
    fast = _sim(monkeypatch, "fast", initial_gap=0.0)
    ref.operator, fast.operator = Hand((40.0, 40.0, 40.0, 12.0)), Hand((40.0, 40.0, 40.0, 12.0))
    twist = (0.002, 0.001, 0.003, 0.0, 0.0, 0.05)
    for k in range(600):
        for s in (ref, fast):
            s.command_twist(twist)
            s.step(1e-3)
            if k % 50 == 0:
                s.contact()
        _assert_same(ref, fast, k)
    assert ref.normal_force > 0.0


def test_a_virtual_operator_trial_world_is_the_same_bit_for_bit(monkeypatch):
    """The world of a ch. 4 trial (the virtual operator's impedance, its plan, the EP controller): equal states."""
    from softlab.api import ParticipantState, TrialSpec
    from softlab_plugins.methods.cooperative_grasp.controller import ControllerOptions, ForceController
    from softlab_plugins.methods.cooperative_grasp.operator import TaskPath
    from softlab_plugins.methods.cooperative_grasp.world import CooperativeTransportWorld

    worlds = []
    for kernel in ("reference", "fast"):
        monkeypatch.setenv(fk.ENV, kernel)
        w = CooperativeTransportWorld(WorldOptions(box={"size": [0.365, 0.34, 0.11], "mass": 0.4}), seed=3)
        trial = TrialSpec(index=0, phase="test", participant="P01", levels={}, codes={}, seed=3)
        part = ParticipantState(id="P01", kind="virtual", seed=3, model={"skill": "naive"}, completed=())
        w.reset(trial, part, task=TaskPath((0, 0, 0.055), (0.47, -0.27, 0.0), rotation=0.61), start=(0, 0, 0.055))
        assert w.sim.kernel == kernel
        worlds.append((w, ForceController(ControllerOptions(), "ep", rate_hz=1000)))
    (wr, cr), (wf, cf) = worlds
    for k in range(3000):
        for w, c in worlds:
            w.sim.command_twist(c.step(w.sim.wrench_plate, (0, 0, 1.0), w.sim.t))
            w.step(1e-3)
        _assert_same(wr.sim, wf.sim, k)
        assert wr.operator.phase == wf.operator.phase
    assert wr.operator.phase > 0.0  # the operator did move the box


def test_the_switch_is_checked(monkeypatch):
    monkeypatch.setenv(fk.ENV, "turbo")
    with pytest.raises(SoftlabError, match="SOFTLAB_CH4_KERNEL='turbo' is not a kernel"):
        TransportSim()
    monkeypatch.setenv(fk.ENV, " Reference ")
    assert TransportSim().kernel == "reference"


def test_auto_falls_back_to_the_reference_without_a_compiler(monkeypatch, tmp_path):
    """No compiler and nothing cached: ``auto`` runs the reference and says why; ``fast`` is one clear error."""
    monkeypatch.setattr(fk, "_lib", None)
    monkeypatch.setattr(fk, "_compiler", lambda: None)
    monkeypatch.setenv("SOFTLAB_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv(fk.ENV, "auto")
    assert TransportSim().kernel == "reference"
    assert "no C compiler" in fk.why_not()
    monkeypatch.setenv(fk.ENV, "fast")
    with pytest.raises(SoftlabError, match="no C compiler"):
        TransportSim()


def test_the_kernel_is_built_into_the_cache_once(monkeypatch, tmp_path):
    monkeypatch.setattr(fk, "_lib", None)
    monkeypatch.setenv("SOFTLAB_CACHE_DIR", str(tmp_path))
    path = fk.build()
    assert path.parent == tmp_path / "kernels" and path.is_file()
    stamp = path.stat().st_mtime_ns
    assert fk.build() == path and path.stat().st_mtime_ns == stamp
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temporary left behind


def _controllers(monkeypatch, method: str, smoother: bool = True, **opts):
    """A reference and a fast controller; ``smoother=False``: the fast one as ``auto`` makes it without the C++
    smoother (the arithmetic compiled, ruckig through its wheel)."""
    from softlab_plugins.methods.cooperative_grasp.controller import ControllerOptions, ForceController

    out = []
    for kernel in ("reference", "fast"):
        monkeypatch.setenv(fk.ENV, kernel)
        if kernel == "fast" and not smoother:
            monkeypatch.setattr(fk, "smoother", lambda: None)
        c = ForceController(ControllerOptions(**opts), method, rate_hz=1000)
        assert c.kernel == kernel
        assert kernel == "reference" or (c._ck.sm is not None) == smoother
        out.append(c)
    return out


def _same_diagnostics(a, b, k):
    for name in ("_wrench", "_e_c", "_xi_d", "_twist", "p_min", "f_n", "f_t", "m_n", "fault"):
        assert getattr(a.last, name) == getattr(b.last, name), (name, k)
    assert (a.clip_count, a.fallback_count) == (b.clip_count, b.fallback_count), k


@pytest.mark.parametrize("method", ["sp", "ep"])
@pytest.mark.parametrize("polygon", [None, [(-0.05, -0.04), (0.06, -0.05), (0.04, 0.05), (-0.05, 0.03), (-0.07, 0.0)]])
@pytest.mark.parametrize("smoother", [True, False], ids=["compiled-ruckig", "wheel-ruckig"])
def test_random_wrenches_give_the_reference_twists_bit_for_bit(monkeypatch, method, polygon, smoother):
    """Seeded random wrenches: the force band, friction excess, vertex lift-off (p_min <= 0) and torsion all
    trigger; every cycle's twist and diagnostics are equal, through a tare and a reset mid-way."""
    rng = np.random.default_rng(5 if polygon is None else 6)
    ref, fast = _controllers(monkeypatch, method, smoother=smoother, polygon=polygon)
    hit = set()
    w = np.zeros(6)
    for k in range(3000):
        if k % 150 == 0:  # a new regime every 0.15 s
            w = np.concatenate([rng.normal(0.0, 8.0, 2), rng.uniform(-40.0, 2.0, 1),
                                rng.normal(0.0, 0.6, 2), rng.normal(0.0, 0.3, 1)])
        if k == 1000:
            for c in (ref, fast):
                c.tare(w * 0.1)
        if k == 2000:
            for c in (ref, fast):
                c.reset()
        raw = w + rng.normal(0.0, 0.05, 6)
        normal = (0.0, 0.0, 1.0) if k < 2500 else (0.1, -0.05, 1.0)  # a tilted normal late on
        ta, tb = ref.step_floats(raw, normal, k * 1e-3), fast.step_floats(raw, normal, k * 1e-3)
        assert ta == tb, k
        _same_diagnostics(ref, fast, k)
        d = ref.last
        hit.add("p_min<=0" if d.p_min <= 0.0 else "p_min>0")
        hit.add("band" if not 5.0 < d.f_n < 25.0 else "in band")
    assert hit == {"p_min<=0", "p_min>0", "band", "in band"}, hit


@pytest.mark.parametrize("bad", ["wrench", "normal", "stale"])
def test_the_fast_controller_faults_as_the_reference(monkeypatch, bad):
    """A non-finite sample, a zero normal or a stamp that stops advancing: the same DeviceFault (kind, message),
    then zero twists until reset."""
    from softlab.errors import DeviceFault

    ref, fast = _controllers(monkeypatch, "ep")
    w = np.array([0.5, -0.2, -12.0, 0.05, 0.02, 0.0])
    for k in range(20):
        assert ref.step_floats(w, (0.0, 0.0, 1.0), k) == fast.step_floats(w, (0.0, 0.0, 1.0), k)
    raw = w.copy()
    normal = (0.0, 0.0, 1.0)
    if bad == "wrench":
        raw[4] = math.nan
    elif bad == "normal":
        normal = (0.0, 0.0, 0.0)
    errors = []
    for c in (ref, fast):
        if bad == "stale":  # the same stamp again and again: the stale_cycles-th repeat faults
            for _ in range(c.options.stale_cycles - 1):
                assert c.step_floats(raw, normal, 19) == c.last._twist
        with pytest.raises(DeviceFault) as exc:
            c.step_floats(raw, normal, 19 if bad == "stale" else 20)
        errors.append((exc.value.kind, exc.value.device, str(exc.value), c.last.fault))
        assert c.step_floats(w, (0.0, 0.0, 1.0), 21) == (0.0,) * 6
    assert errors[0] == errors[1]
    for c in (ref, fast):
        c.reset()
    for k in range(22, 60):
        assert ref.step_floats(w, (0.0, 0.0, 1.0), k) == fast.step_floats(w, (0.0, 0.0, 1.0), k)
    _same_diagnostics(ref, fast, 60)


def test_an_unwritable_cache_falls_back_with_a_reason(monkeypatch, tmp_path):
    """The cache folder cannot be created (a file is in the way): ``auto`` runs the reference, ``fast`` says why."""
    monkeypatch.setattr(fk, "_lib", None)
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("SOFTLAB_CACHE_DIR", str(blocker / "cache"))
    monkeypatch.setenv(fk.ENV, "auto")
    assert TransportSim().kernel == "reference"
    assert "cannot write the ch. 4 kernel" in fk.why_not()
    monkeypatch.setenv(fk.ENV, "fast")
    with pytest.raises(SoftlabError, match="SOFTLAB_CACHE_DIR"):
        TransportSim()


def test_the_compiled_smoother_retries_and_clips_as_the_reference(monkeypatch):
    """ruckig's step with limits it refuses (a zero acceleration limit: the retry with the unscaled limits) and
    targets beyond the norm bounds (the clip): the compiled smoother gives the reference's twist, acceleration
    and counts bit for bit."""
    import ctypes

    ref, fast = _controllers(monkeypatch, "ep")
    if fast._ck.sm is None:
        pytest.skip(f"no compiled smoother: {fk.smoother_why_not()}")
    lib = fk.load_smoother()
    smooth = lib.softlab_ch4_smooth
    smooth.argtypes = [ctypes.c_void_p] * 6
    D6 = ctypes.c_double * 6
    v, a = D6(), D6()
    rng = np.random.default_rng(11)
    retried = clipped = 0
    target = [0.0] * 6
    for k in range(3000):
        if k % 400 == 0:  # held long enough for the twist to reach it: beyond the norm bounds, clipped
            target = [float(x) for x in rng.normal(0.0, 0.4, 6)]
        amax = [float(x) for x in np.abs(rng.normal(1.0, 0.5, 6)) + 1e-3]
        jerk = [float(x) for x in np.abs(rng.normal(30.0, 10.0, 6)) + 1e-3]
        if k % 7 == 0:
            amax[k % 6] = 0.0  # ruckig refuses it
        nv = ref._otg_step(target, amax, jerk)
        flags = smooth(fast._ck.sm, D6(*target), D6(*amax), D6(*jerk), v, a)
        assert list(v) == list(nv) and list(a) == list(ref._a), k
        retried += flags & 1
        clipped += (flags >> 1) & 1
        assert (retried, clipped) == (ref.fallback_count, ref.clip_count), k
    assert retried > 100 and clipped > 100, (retried, clipped)
    pos, vel, acc = fast._ck.smoother_state()
    assert (pos, vel, acc) == (list(ref._inp.current_position), list(ref._inp.current_velocity),
                               list(ref._inp.current_acceleration))


def test_another_ruckig_keeps_the_wheel_for_the_smoothing(monkeypatch):
    """With a ruckig other than the vendored sources' version installed, the compiled smoother could round
    differently from the reference: ``auto`` runs ruckig through the wheel and says why; ``fast`` refuses."""
    from softlab_plugins.methods.cooperative_grasp.controller import ControllerOptions, ForceController

    monkeypatch.setattr(fk, "_smoother", None)
    monkeypatch.setattr(fk, "_installed_ruckig", lambda: "0.0.1")
    monkeypatch.setenv(fk.ENV, "auto")
    c = ForceController(ControllerOptions(), "ep", rate_hz=1000)
    assert c.kernel == "fast" and c._ck.sm is None
    assert f"ruckig {fk.RUCKIG_VERSION}, the reference path's is 0.0.1" in fk.smoother_why_not()
    monkeypatch.setenv(fk.ENV, "fast")
    with pytest.raises(SoftlabError, match="ruckig=="):
        ForceController(ControllerOptions(), "ep", rate_hz=1000)

"""The ``magnetic_actuation`` method: the thesis's ch. 2 scenarios simulated on the RBO Hand 2 in MuJoCo.

One trial is one scenario (the trial's level ``scenario``, else the option):

- ``guidance`` (§2.2.1, Fig. 2.2): the index finger at 10 kPa, an
  electromagnet at its node 8 (the fingertip) and an N52 cylinder at the
  target, displaced by ``displacement_mm`` = [25, 10, 4] mm from where the
  finger rests. The displacement is given in the fingertip's frame: x along
  the tip's closing path (an under-pressurised finger stops short of its
  target, the thesis's "uncertainties affecting the hand nominal working
  pressure"), y sideways towards the thumb, z out of the tip. The finger
  first settles with the coil off; then the current is switched on. Success:
  the tip's magnet within ``tolerance_mm`` of touching the target's.
- ``mug_handle`` (Fig. 2.3): the finger closes from open to ``close_kpa``;
  the handle's magnet sits 20 mm to the side of where the closure ends (the
  handle's inside, which the tip should hook; its shape is not modelled).
  Success as for guidance, while the finger moves.
- ``noncontact`` (§2.2.2, Fig. 2.5): the comb (5 × 15 × 0.3 cm, 25 g) on a
  table ``gap_mm`` (80) below the palm's node 4; ``force_model`` ``ucore``
  (the U-core of §2.2.2 on a soft plate) or ``dipole`` (the palm's
  electromagnet and the N52 cylinder at the comb's middle). Metrics say by
  how much the force falls short of the weight and what would lift it (the
  gap, the current). Success: lifted by 10 mm (or 90 % of a shorter gap: up
  to the palm).
- ``adduction`` / ``abduction`` / ``abduction_asymmetric`` (§2.3.1, Figs.
  2.6-2.8, §2.4): index and middle fingertip electromagnets (moments along the
  fingers' lateral axis, N-S-N-S), the fingers splayed to ``initial_gap_mm``
  (28); abduction reverses the middle finger's current; the asymmetric case
  adds ``asym_kpa`` to the middle finger only. Success: adduction to contact,
  abduction to ``abduction_gap_mm`` (43) within the tolerance.

Any option can be set per trial by a protocol variable of the same name
(e.g. ``current``, ``lateral_ratio``, ``core_length_mm``). The stream
``trajectory`` holds t (s), the moving magnet's position ``p1_x/y/z`` and the
other's ``p2_x/y/z`` (m, wrist frame), their ``distance`` (m) and the magnetic
force on the moving one ``f_x/y/z`` (N). Untuned: docs/ch2_magnetics.md sets
the results beside the thesis's figures.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from softlab.api import Method, TrialResult

SCENARIOS = ("guidance", "mug_handle", "noncontact", "adduction", "abduction", "abduction_asymmetric")
METRICS = ("initial_distance_mm", "final_distance_mm", "min_distance_mm", "max_distance_mm", "moment_em",
           "moment_pm", "force_start_mN", "weight_ratio", "lift_gap_mm", "lift_current_a", "lift_mm",
           "kinetic_energy_end", "sim_seconds")


class MagneticActuationOptions(BaseModel):
    """Options of the ch. 2 scenarios (SI units unless the name says otherwise)."""

    model_config = ConfigDict(extra="forbid")
    scenario: Literal[SCENARIOS] = Field("guidance", description="which scenario, when no 'scenario' variable")
    rate_hz: float = Field(100.0, gt=0, le=1000, description="Hz, control and recording rate")
    duration_s: float = Field(3.0, gt=0, le=60, description="s, simulated time after the magnets are switched on")
    finger: Literal["index", "middle", "ring", "little"] = Field("index", description="guided finger")
    pressure_kpa: float = Field(10.0, ge=0, le=80, description="kPa, the finger's chamber (guidance; DoA base)")
    close_kpa: float = Field(20.0, ge=0, le=80, description="kPa, the mug-handle closing pressure")
    displacement_mm: list[Annotated[float, Field(ge=-200, le=200)]] = Field(
        [25.0, 10.0, 4.0], min_length=3, max_length=3, description="mm, target from the resting tip (fingertip frame)")
    turns: float = Field(1200, gt=0, le=1e5, description="electromagnet windings N")
    current: float = Field(0.41, ge=-20, le=20, description="A, electromagnet current i")
    coil_area_mm2: float = Field(133.0, gt=0, le=1e4, description="mm², coil cross-section S")
    core_br: float = Field(0.49, ge=0, le=2.5, description="T, core remanence (iron-silicon)")
    core_length_mm: float = Field(0.0, ge=0, le=100, description="mm, core length (volume = S × length); the "
                                                                "thesis gives none: 0 counts the coil only")
    magnet_br: float = Field(1.0, gt=0, le=1.6, description="T, permanent magnet remanence (thesis's N52: 1 T)")
    magnet_diameter_mm: float = Field(10.0, gt=0, le=100, description="mm")
    magnet_height_mm: float = Field(5.0, gt=0, le=100, description="mm")
    tolerance_mm: float = Field(2.0, ge=0, le=50, description="mm, success margin on a distance")
    lateral_ratio: float | None = Field(None, gt=0, le=1000, description="sideways/bending stiffness (default: "
                                                                           "the world's)")
    gap_mm: float = Field(80.0, gt=0, le=500, description="mm, palm face to the comb's top (non-contact)")
    gap_area_cm2: float = Field(1.0, gt=0, le=100, description="cm², U-core pole face A_g")
    force_model: Literal["ucore", "dipole"] = Field("ucore", description="non-contact: U-core or dipole pair")
    initial_gap_mm: float = Field(28.0, gt=18, le=80, description="mm, fingertip magnets' distance before (DoA)")
    abduction_gap_mm: float = Field(43.0, gt=18, le=120, description="mm, the thesis's abducted distance")
    asym_kpa: float = Field(5.0, ge=0, le=80, description="kPa added to the middle finger (asymmetric case)")


class MagneticActuation(Method):
    """Ch. 2 scenarios on the simulated RBO Hand 2: guidance, mug handle, non-contact lift, ad/abduction."""

    name = "magnetic_actuation"
    summary = "Magnetic guidance, non-contact lift and finger ad/abduction on the RBO Hand 2 (thesis ch. 2)"
    roles: dict = {}
    Options = MagneticActuationOptions

    @classmethod
    def metric_names(cls, options):
        return METRICS

    def run_trial(self, ctx: Any) -> TrialResult:
        from softlab.errors import SoftlabError

        if ctx.world is None or not callable(getattr(ctx.world, "build", None)):
            raise SoftlabError("magnetic_actuation needs the magnetic_hand world",
                               hint="set `world: {plugin: magnetic_hand}` in the protocol")
        o = self._trial_options(ctx)
        run = {"guidance": _guidance, "mug_handle": _mug_handle, "noncontact": _noncontact}.get(o.scenario, _doa)
        return run(ctx, o)

    def _trial_options(self, ctx: Any) -> MagneticActuationOptions:
        """The options with the trial's levels of the same names applied (checked like the options)."""
        from softlab.errors import SoftlabError

        base = self.options.model_dump()
        levels = {k: v for k, v in ctx.trial.levels.items() if k in MagneticActuationOptions.model_fields}
        try:
            return MagneticActuationOptions(**{**base, **levels})
        except Exception as exc:
            raise SoftlabError(f"trial {ctx.trial.index}: levels {levels} are not valid options: {exc}") from None


# -- shared pieces ----------------------------------------------------------------------------------


def _moments(o: MagneticActuationOptions) -> tuple[float, float]:
    """(electromagnet, permanent magnet) moments, A·m² (§2.2.1, Eq. 2.6)."""
    from softlab_plugins.magnetics.physics import cylinder_moment, electromagnet_moment

    s = o.coil_area_mm2 * 1e-6
    em = float(electromagnet_moment(o.turns, o.current, s, core_br=o.core_br, core_volume=s * o.core_length_mm * 1e-3))
    pm = float(cylinder_moment(o.magnet_br, o.magnet_diameter_mm * 1e-3, o.magnet_height_mm * 1e-3))
    return em, pm


def _fingertip_frame(sim, finger: str):
    """(x: the tip's closing direction, y: sideways towards the thumb, z: out of the tip), world axes."""
    import numpy as np

    R = sim.body_frame(f"{finger}_seg5")
    x, y = -R[:, 2], R[:, 1]
    return x, y, np.cross(x, y)


def _settle(ctx: Any, o: MagneticActuationOptions, seconds: float = 1.5) -> None:
    ctx.control_loop(lambda tick: True, rate_hz=o.rate_hz, max_ticks=int(round(seconds * o.rate_hz)))


def _track(ctx: Any, o: MagneticActuationOptions, sim, moving, other, k_moving: int = 0, until=None,
           ramp=None) -> dict:
    """Run ``duration_s`` with the magnets on, recording the trajectory; returns the distances' summary."""
    import numpy as np

    rows: list[list[float]] = []
    t0 = ctx.clock.now()

    def step(tick):
        if ramp is not None:
            ramp(tick.index / o.rate_hz)
        p1, p2 = moving(), other()
        f = sim.last_force[k_moving] if len(sim.last_force) else np.zeros(3)
        rows.append([ctx.clock.now(), *p1, *p2, float(np.linalg.norm(p1 - p2)), *f])
        return True if until is None else not until(p1, p2)

    ctx.control_loop(step, rate_hz=o.rate_hz, max_ticks=int(round(o.duration_s * o.rate_hz)))
    a = np.asarray(rows)
    cols = ["p1_x", "p1_y", "p1_z", "p2_x", "p2_y", "p2_z", "distance", "f_x", "f_y", "f_z"]
    ctx.record("trajectory", {c: a[:, j + 1] for j, c in enumerate(cols)}, t=a[:, 0])
    d = a[:, 7]
    return {"initial_distance_mm": float(d[0] * 1e3), "final_distance_mm": float(d[-1] * 1e3),
            "min_distance_mm": float(d.min() * 1e3), "max_distance_mm": float(d.max() * 1e3),
            "sim_seconds": float(ctx.clock.now() - t0), "kinetic_energy_end": sim.kinetic_energy(),
            "p1_end": a[-1, 1:4], "p1_start": a[0, 1:4]}


def _result(ok: bool, outcome: str, metrics: dict, notes: str = "") -> TrialResult:
    clean = {k: float(v) for k, v in metrics.items() if k in METRICS}
    return TrialResult(success=bool(ok), outcome=outcome, metrics=clean, notes=notes)


# -- guidance (§2.2.1, Figs. 2.2-2.3) -------------------------------------------------------------------


def _nominal_tip(ctx, o, finger: str, kpa: float):
    """Where the tip rests at ``kpa`` with no magnet (and its frame there): a scene of its own, settled."""
    from .sim import MagneticHandSim, SceneSpec, settle

    spec = SceneSpec(lateral_fingers=(finger,))
    if o.lateral_ratio is not None:
        spec.lateral_ratio = o.lateral_ratio
    else:
        spec.lateral_ratio = ctx.world.options.lateral_ratio
    sim = MagneticHandSim(spec)
    sim.set_pressure({finger: kpa})
    settle(sim)
    return sim.site_pos(f"{finger}_tip"), _fingertip_frame(sim, finger)


def _scene(ctx, o, **kw):
    """The trial's scene, built in the world (a trial's ``lateral_ratio`` level over the world's option)."""
    from .sim import SceneSpec

    return ctx.world.build(SceneSpec(**kw), o.lateral_ratio)


def _guidance(ctx: Any, o: MagneticActuationOptions) -> TrialResult:
    import numpy as np

    from softlab_plugins.magnetics.physics import dipole_force

    from .sim import TARGET_RADIUS, TIP_RADIUS, Dipole

    f = o.finger
    ctx.state("nominal")
    p_f, (x, y, z) = _nominal_tip(ctx, o, f, o.pressure_kpa)
    r = np.asarray(o.displacement_mm) * 1e-3
    target = p_f + r[0] * x + r[1] * y + r[2] * z
    em, pm = _moments(o)
    # the tip's moment along its closing direction (-z of the distal segment), the target's parallel to it
    # at the start: coaxial along the displacement's main axis, so they attract (N-S-N-S)
    sim = _scene(ctx, o, lateral_fingers=(f,), target=tuple(target),
                 dipoles=[Dipole("electromagnet", f"{f}_seg5", (0.0, 0.0, -em), site=f"{f}_tip"),
                          Dipole("magnet", "target", tuple(pm * x))])
    sim.set_pressure({f: o.pressure_kpa})
    sim.scale[0] = 0.0  # coil off while the finger settles (a zero current is the same off: no core term)
    ctx.state("settle")
    _settle(ctx, o)
    sim.scale[0] = 1.0
    ctx.state("guided")
    touch = TIP_RADIUS + TARGET_RADIUS
    s = _track(ctx, o, sim, lambda: sim.site_pos(f"{f}_tip"), lambda: target.copy())
    p0 = s["p1_start"]
    f0 = dipole_force(pm * x, em * x, p0 - target) if em != 0 else np.zeros(3)
    ok = s["final_distance_mm"] <= (touch * 1e3 + o.tolerance_mm)
    m = {**s, "moment_em": em, "moment_pm": pm, "force_start_mN": float(np.linalg.norm(f0) * 1e3)}
    return _result(ok, "reached" if ok else "short", m,
                   f"contact at {touch * 1e3:.0f} mm between the magnets' centres (tip capsule + target sphere)")


def _mug_handle(ctx: Any, o: MagneticActuationOptions) -> TrialResult:
    """Guidance while the finger closes: the handle's magnet 20 mm to the side of where the closure ends.

    The handle's shape is not modelled (a ring across a curling finger's path
    stops its proximal segments before its tip gets through): only its
    magnet, at the point of the handle the tip should hook, in a sphere.
    """
    import numpy as np

    from softlab_plugins.magnetics.physics import dipole_force

    from .sim import TARGET_RADIUS, TIP_RADIUS, Dipole

    f = o.finger
    ctx.state("nominal")
    p_end, (x, y, z) = _nominal_tip(ctx, o, f, o.close_kpa)
    hook = p_end + 0.020 * y + 0.002 * x  # the handle's inside, beside the closing finger's end
    em, pm = _moments(o)
    # the offset is sideways, so here the tip's coil and the handle's magnet face each other sideways
    # (coaxial along y: attracting; along the closing path they would sit side by side and repel)
    sim = _scene(ctx, o, lateral_fingers=(f,), target=tuple(hook),
                 dipoles=[Dipole("electromagnet", f"{f}_seg5", (0.0, em, 0.0), site=f"{f}_tip"),
                          Dipole("magnet", "target", tuple(pm * y))])
    ctx.state("closing")

    def ramp(t):
        sim.set_pressure({f: o.close_kpa * min(1.0, t / 1.0)})

    s = _track(ctx, o, sim, lambda: sim.site_pos(f"{f}_tip"), lambda: hook.copy(), ramp=ramp)
    touch = TIP_RADIUS + TARGET_RADIUS
    ok = s["final_distance_mm"] <= touch * 1e3 + o.tolerance_mm
    f_end = dipole_force(pm * y, em * y, p_end - hook) if em != 0 else np.zeros(3)  # where the closure ends
    m = {**s, "moment_em": em, "moment_pm": pm, "force_start_mN": float(np.linalg.norm(f_end) * 1e3)}
    return _result(ok, "hooked" if ok else "missed the handle", m,
                   f"the handle's magnet 20 mm beside the end of a closure to {o.close_kpa:g} kPa")


# -- non-contact manipulation (§2.2.2, Fig. 2.5) ----------------------------------------------------------


def _noncontact(ctx: Any, o: MagneticActuationOptions) -> TrialResult:
    import numpy as np

    from softlab_plugins.magnetics.physics import dipole_force, ucore_force, ucore_lift_gap

    from .sim import COMB_MASS, COMB_SIZE, G, PALM_NODE4, Dipole

    face = PALM_NODE4[2]
    gap = o.gap_mm * 1e-3
    comb_z = face - gap - COMB_SIZE[2] / 2
    em, pm = _moments(o)
    weight = COMB_MASS * G
    node = np.asarray(PALM_NODE4)
    if o.force_model == "ucore":
        area = o.gap_area_cm2 * 1e-4
        sim = _scene(ctx, o, comb_at=comb_z, ucore={"turns": o.turns, "current": o.current, "area": area,
                                                   "face_z": face})
        f0 = float(ucore_force(o.turns, o.current, area, gap)) if o.current else 0.0
        lift_gap = float(ucore_lift_gap(o.turns, o.current, area, COMB_MASS)) if o.current else 0.0
    else:
        # the palm's electromagnet (axis along -z, out of the palm) and the comb's N52 at its middle,
        # coaxial and parallel: they attract
        sim = _scene(ctx, o, comb_at=comb_z,
                     dipoles=[Dipole("comb_magnet", "comb", (0.0, 0.0, -pm)),
                              Dipole("electromagnet", "palm_body", (0.0, 0.0, -em), pos=PALM_NODE4)])
        r0 = np.array([0.0, 0.0, comb_z - face])
        f0 = float(dipole_force([0, 0, -em], [0, 0, -pm], r0)[2]) if em else 0.0  # on the comb, + is up
        # coaxial dipoles: F = 3 mu0 m1 m2 / (2 pi r^4), so the lifting distance is where F = m g
        lift_gap = float((3 * 4e-7 * np.pi * abs(em * pm) / (2 * np.pi * weight)) ** 0.25) if em else 0.0
    ratio = f0 / weight
    # the current that lifts it from here: the U-core's pull goes as i², the dipole pair's as i (the
    # coil's moment N i S; a core's remanent part, if any, does not follow the current and is left out)
    lift_current = abs(o.current) * (1.0 / np.sqrt(ratio) if o.force_model == "ucore" else 1.0 / ratio) \
        if ratio > 0 else float("inf")
    z0 = sim.body_pos("comb")[2]
    ctx.state("attracting")
    s = _track(ctx, o, sim, lambda: sim.body_pos("comb"), lambda: node.copy())
    lift = float(s["p1_end"][2] - z0)
    # lifted: up by 10 mm, or to the palm where the gap is shorter (its last 10 % is the soft contact)
    ok = lift >= min(0.010, 0.9 * gap)
    m = {**s, "moment_em": em, "moment_pm": pm if o.force_model == "dipole" else 0.0, "force_start_mN": f0 * 1e3,
         "weight_ratio": ratio, "lift_gap_mm": lift_gap * 1e3, "lift_mm": lift * 1e3}
    if np.isfinite(lift_current):
        m["lift_current_a"] = float(lift_current)
    notes = (f"{o.force_model}: {f0 * 1e3:.3g} mN against a {weight * 1e3:.0f} mN weight ({100 * ratio:.2g} %); "
             f"lifts from {lift_gap * 1e3:.2f} mm{' (between the centres)' if o.force_model == 'dipole' else ''} "
             f"or with {lift_current:.3g} A at {o.gap_mm:g} mm")
    return _result(ok, "lifted" if ok else "stays on the table", m, notes)


# -- degrees of actuation (§2.3.1, Figs. 2.6-2.8, §2.4) -----------------------------------------------------


def _splay_for_gap(sim, gap: float) -> float:
    """The lateral rest angle (rad, ± on index/middle) that puts the open fingertips ``gap`` (m) apart."""
    import numpy as np

    mj, m, d = sim._mj, sim.model, sim.data
    adr = [m.jnt_qposadr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, f"{f}_lat{i}")] for f in ("index", "middle")
           for i in range(6)]

    def dist(theta):
        for k, a in enumerate(adr):
            d.qpos[a] = theta if k < 6 else -theta
        mj.mj_kinematics(m, d)
        return float(np.linalg.norm(d.site_xpos[sim.site("index_tip")] - d.site_xpos[sim.site("middle_tip")]))

    lo, hi = -0.1, 0.1
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if dist(mid) < gap else (lo, mid)
    return 0.5 * (lo + hi)


def _doa(ctx: Any, o: MagneticActuationOptions) -> TrialResult:
    import numpy as np

    from .sim import TIP_RADIUS, Dipole, MagneticHandSim, SceneSpec

    em, _ = _moments(o)
    probe = MagneticHandSim(SceneSpec(lateral_fingers=("index", "middle")))
    theta = _splay_for_gap(probe, o.initial_gap_mm * 1e-3)
    sign = 1.0 if o.scenario == "adduction" else -1.0  # abduction: the middle finger's current reversed
    sim = _scene(ctx, o, lateral_fingers=("index", "middle"), splay={"index": theta, "middle": -theta},
                 dipoles=[Dipole("index_em", "index_seg5", (0.0, em, 0.0), site="index_tip"),
                          Dipole("middle_em", "middle_seg5", (0.0, sign * em, 0.0), site="middle_tip")])
    extra = o.asym_kpa if o.scenario == "abduction_asymmetric" else 0.0
    sim.set_pressure({"index": o.pressure_kpa, "middle": o.pressure_kpa + extra})
    sim.scale[:] = 0.0
    ctx.state("settle")
    _settle(ctx, o)
    sim.scale[:] = 1.0
    ctx.state(o.scenario)
    s = _track(ctx, o, sim, lambda: sim.site_pos("index_tip"), lambda: sim.site_pos("middle_tip"))
    touch = 2 * TIP_RADIUS * 1e3
    if o.scenario == "adduction":
        ok = s["final_distance_mm"] <= touch + o.tolerance_mm
        outcome = "adducted" if ok else "not adducted"
    else:
        ok = s["final_distance_mm"] >= o.abduction_gap_mm - o.tolerance_mm
        if ok:
            outcome = "abducted"
        elif s["final_distance_mm"] < s["initial_distance_mm"] - o.tolerance_mm:
            outcome = "adducted instead"  # §2.4: the separation turned into an adduction
        else:
            outcome = "not abducted"
    m = {**s, "moment_em": em, "moment_pm": em}
    return _result(ok, outcome, m, f"splay {np.degrees(theta):.2f}° per lateral hinge for a "
                                   f"{o.initial_gap_mm:g} mm start; contact at {touch:.0f} mm")

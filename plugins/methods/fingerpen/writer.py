"""The virtual writer: a seeded model of a participant tracing figures and writing words on a touchscreen.

A pure function of the participant (seed, completed trials, the protocol's
``participants.model`` options) and the trial's seed: a resumed run writes
exactly what an uninterrupted one would have.

Model (assumptions, all written down because the thesis measures people,
not a model):

- **Participant.** Base speed ``v`` (px/s), tracking noise ``σ`` (px) and
  word size ``s`` are log-normal across participants (medians and log-sds
  are options). Handwriting size, speed and precision are highly
  subject-specific (thesis §5.4), hence the spread.
- **Posture.** Each posture multiplies speed, noise and the word's width and
  height (``postures:``). Each participant's own multiplier is the
  posture's, times a log-normal factor (``posture_sd``), independent per
  posture: individual differences in how a posture suits a hand.
  With equal multipliers for every posture (the default) the postures are
  exchangeable: this is the *null writer* the analysis is tested on.
  Opt-in (``from_manipulability``): the multipliers also take the hand
  model's writing-plane velocity ellipses into account
  (:func:`manipulability_gains`).
- **Practice.** A posture marked ``unfamiliar: u`` starts with its noise
  multiplied by ``1 + u`` and relaxes as ``1 + u·exp(−n/τ)`` after ``n``
  completed trials in that posture (the participant's own ``u`` and ``τ``
  are log-normal around ``unfamiliar`` and ``practice_tau``: some find a
  new posture hard, some do not).
- **Movement.** The pen-tip speed along the path follows the two-thirds
  power law of human drawing (Lacquaniti, Terzuolo & Viviani 1983),
  v = v_max·(1 + κ/κ0)^(−1/3), so it is ``v_max`` on straight lines and
  falls as κ^(−1/3) in tight curves; it ramps up and down over the first
  and last ``ramp_px`` of each stroke. Pen-up moves between strokes take
  ``lift_s`` plus the distance at twice ``v_max``.
- **Error.** The tip deviates from the path by a 2-D Ornstein–Uhlenbeck
  process (time constant ``tau_err_s``) whose stationary sd grows with the
  square root of the local speed, σ·√(v/v_ref): the speed–accuracy
  trade-off that the thesis's §5.3 argument relies on.
- **Trial to trial.** The speed varies by a log-normal factor
  (``trial_speed_sd``) from one trial to the next.
- **Sampling.** ~50 Hz (thesis §5.4) with a small jitter of the intervals,
  as a browser's pointer events arrive.

Nothing here is fitted to the thesis's results.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from softlab.lazyimport import module

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy


class PostureParams(BaseModel):
    """Multipliers a posture applies to a participant's base writing (1 = no change)."""

    model_config = ConfigDict(extra="forbid")

    speed: float = Field(1.0, gt=0, description="multiplier of the maximum pen-tip speed")
    noise: float = Field(1.0, gt=0, description="multiplier of the tracking noise")
    size_x: float = Field(1.0, gt=0, description="multiplier of the word's width")
    size_y: float = Field(1.0, gt=0, description="multiplier of the word's height")
    unfamiliar: float = Field(0.0, ge=0, description="extra relative noise before practice (decays with practice)")
    pointer: str = Field("touch", description="Pointer Events pointerType this posture produces (touch, pen)")
    from_manipulability: Literal["section", "projection"] | None = Field(
        None, description="also scale width, height and speed by the hand model's writing-plane ellipse "
        "(fingerpen/freefinger only; see manipulability_gains)")


class WriterModel(BaseModel):
    """Options of the virtual participants (the protocol's ``participants.model``)."""

    model_config = ConfigDict(extra="forbid")

    speed_px_s: float = Field(260.0, gt=0, description="median maximum pen-tip speed (CSS px/s)")
    speed_sd: float = Field(0.30, ge=0, description="log-sd of the speed across participants")
    noise_px: float = Field(3.0, gt=0, description="median tracking-error sd at v_ref (CSS px)")
    noise_sd: float = Field(0.35, ge=0, description="log-sd of the noise across participants")
    size: float = Field(1.0, gt=0, description="median word size relative to the nominal letters")
    size_sd: float = Field(0.15, ge=0, description="log-sd of the word size across participants")
    posture_sd: float = Field(0.12, ge=0, description="log-sd of a participant's own posture multiplier")
    v_ref_px_s: float = Field(200.0, gt=0, description="speed at which the tracking sd equals the noise (px/s)")
    kappa0: float = Field(1 / 40, gt=0, description="curvature scale of the two-thirds power law (1/px)")
    tau_err_s: float = Field(0.15, gt=0, description="time constant of the tracking error (s)")
    ramp_px: float = Field(12.0, ge=0, description="arc length of the speed ramp at stroke ends (px)")
    lift_s: float = Field(0.18, ge=0, description="pause of a pen-up move between strokes (s)")
    start_error_px: float = Field(2.0, ge=0, description="sd of where the first touch lands around the start (px)")
    unfamiliar_sd: float = Field(1.0, ge=0, description="log-sd across participants of a posture's unfamiliarity")
    practice_tau: float = Field(6.0, gt=0, description="median practice time constant (trials)")
    practice_sd: float = Field(0.3, ge=0, description="log-sd of the practice time constant")
    trial_speed_sd: float = Field(0.08, ge=0, description="log-sd of the speed from one trial to the next")
    rate_hz: float = Field(50.0, gt=0, description="touch sampling rate (Hz)")
    rate_jitter: float = Field(0.08, ge=0, description="relative sd of the sampling interval")
    posture_variable: str = Field("posture", description="the protocol variable that names the posture")
    postures: dict[str, PostureParams] = Field(
        default_factory=dict, description="posture level -> multipliers; missing postures use 1 (null writer)"
    )
    manipulability_reference: str = Field("freefinger", description="posture the ellipse ratios are taken against")
    manipulability_exponent: float = Field(0.1, ge=0, le=1, description="gain = (ellipse ratio)^exponent (assumed)")

    @model_validator(mode="after")
    def _manipulability_postures(self) -> "WriterModel":
        known = ("fingerpen", "freefinger")
        for name, pp in self.postures.items():
            if pp.from_manipulability and (name not in known or self.manipulability_reference not in known):
                raise ValueError(f"from_manipulability needs postures the hand model knows ({', '.join(known)}); "
                                 f"got '{name}' against '{self.manipulability_reference}'")
        return self


@dataclass(frozen=True)
class WriterParams:
    """One participant's writing in one posture at one point of practice."""

    speed: float  # px/s (maximum, straight lines)
    noise: float  # px at v_ref
    size_x: float
    size_y: float
    pointer: str


def _participant_draws(seed: int) -> np.ndarray:
    """Standard-normal draws fixed by the participant's seed (base traits and practice rate)."""
    return np.random.default_rng([int(seed), 0x5EED_F1]).standard_normal(5)


def _posture_draws(seed: int, posture: str) -> np.ndarray:
    """Standard-normal draws fixed by the participant's seed and the posture's name."""
    tag = int.from_bytes(str(posture).encode()[:8].ljust(8, b"\0"), "little")
    return np.random.default_rng([int(seed), 0x9057, tag]).standard_normal(4)


def _ray(semi, dirs, e) -> float:
    """Length of an ellipse's ray along the unit vector e (semi-axes, unit axis directions)."""
    return 1.0 / math.sqrt(sum((e[0] * d[0] + e[1] * d[1]) ** 2 / a**2 for a, d in zip(semi, dirs)))


_GAINS: dict[tuple, tuple[float, float, float]] = {}


def manipulability_gains(posture: str, reference: str = "freefinger", kind: str = "section",
                         exponent: float = 0.1) -> tuple[float, float, float]:
    """(width, height, speed) multipliers of ``posture`` from the hand model's writing-plane ellipses.

    The thesis's argument (§5.3, §5.5): a posture that can move faster along
    a direction draws longer, less controlled traits along it. Here the ray
    of the velocity ellipse (Eqs. 5.4, 5.5 cut by the writing plane) along the
    screen's x (transverse) and y (longitudinal) axes, relative to the
    reference posture's, scales the word's width and height, and the ratio of
    the ellipses' mean radii sqrt(area) scales the speed, each raised to
    ``exponent``. The exponent is an assumption: the thesis gives no gain
    from velocity capability to trait length, and exponent 1 (a word 6 times
    narrower) is not what anyone writes.
    """
    key = (posture, reference, kind, exponent)
    if key not in _GAINS:
        from softlab_plugins.hands.human_hand.manipulability import writing_plane_ellipse

        p = writing_plane_ellipse(posture, kind=kind)
        r = writing_plane_ellipse(reference, kind=kind)
        gx = _ray(p["semi_axes"], p["directions"], (1.0, 0.0)) / _ray(r["semi_axes"], r["directions"], (1.0, 0.0))
        gy = _ray(p["semi_axes"], p["directions"], (0.0, 1.0)) / _ray(r["semi_axes"], r["directions"], (0.0, 1.0))
        gv = math.sqrt(p["area"] / r["area"])
        _GAINS[key] = (gx**exponent, gy**exponent, gv**exponent)
    return _GAINS[key]


def writer_params(model: WriterModel, seed: int, posture: str, practice: int = 0) -> WriterParams:
    """The participant's writing in ``posture`` after ``practice`` completed trials in it."""
    z = _participant_draws(seed)
    zp = _posture_draws(seed, posture)
    pp = model.postures.get(str(posture), PostureParams())
    if pp.from_manipulability:
        gx, gy, gv = manipulability_gains(str(posture), model.manipulability_reference, pp.from_manipulability,
                                          model.manipulability_exponent)
        pp = pp.model_copy(update={"size_x": pp.size_x * gx, "size_y": pp.size_y * gy, "speed": pp.speed * gv})
    speed = model.speed_px_s * math.exp(model.speed_sd * z[0]) * pp.speed * math.exp(model.posture_sd * zp[0])
    noise = model.noise_px * math.exp(model.noise_sd * z[1]) * pp.noise * math.exp(model.posture_sd * zp[1])
    size = model.size * math.exp(model.size_sd * z[2])
    sx = size * pp.size_x * math.exp(model.posture_sd * zp[2])
    sy = size * pp.size_y * math.exp(model.posture_sd * zp[3])
    if pp.unfamiliar > 0:
        tau = model.practice_tau * math.exp(model.practice_sd * z[3])
        u = pp.unfamiliar * math.exp(model.unfamiliar_sd * z[4])
        noise *= 1.0 + u * math.exp(-practice / tau)
    return WriterParams(speed=speed, noise=noise, size_x=sx, size_y=sy, pointer=pp.pointer)


def model_of(state) -> WriterModel:
    """The writer model of a ParticipantState (the engine passes it validated, or as a plain dict)."""
    m = getattr(state, "model", None)
    if isinstance(m, WriterModel):
        return m
    if isinstance(m, BaseModel):
        m = m.model_dump()
    return WriterModel.model_validate(dict(m or {}))


def _speed_profile(path: np.ndarray, vmax: float, kappa0: float, ramp: float) -> np.ndarray:
    """Speed (px/s) at each point of a path resampled at 1 px: two-thirds power law plus end ramps."""
    n = len(path)
    if n < 3:
        return np.full(n, vmax)
    d = np.diff(path, axis=0)
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    turn = np.abs(np.diff(heading))  # rad per 1 px step = curvature (1/px)
    # smooth over ~7 px: a corner becomes a tight curve, as a finger cannot turn instantly
    k = np.convolve(np.concatenate([[turn[0]], turn, [turn[-1]]]), np.ones(7) / 7, mode="same")
    kappa = np.concatenate([[k[0]], k])[:n]
    v = vmax * (1.0 + kappa / kappa0) ** (-1.0 / 3.0)
    if ramp > 0:
        s = np.arange(n, dtype=float)
        edge = np.minimum(s, s[-1] - s) / ramp
        v *= np.clip(0.15 + 0.85 * np.sin(np.clip(edge, 0, 1) * math.pi / 2), 0.15, 1.0)
    return v


def write_strokes(strokes, params: WriterParams, model: WriterModel, rng: np.random.Generator,
                  *, offset=(0.0, 0.0), scale_about=None) -> dict[str, np.ndarray]:
    """Touch samples of one participant drawing ``strokes`` (CSS px), as columns t, x, y, stroke.

    ``offset`` is added to every touch (the displaced copy's start circle
    relative to the figure); ``scale_about`` (x, y) scales the strokes by the
    participant's word size about that point (words only; a traced figure is
    followed at its own size). ``t`` starts at the first touch (0 s).
    """
    from softlab_plugins.methods.fingerpen.figures import resample

    ts, xs, ys, ks = [], [], [], []
    # nobody draws twice at the same pace: a trial-to-trial speed factor
    vmax = params.speed * math.exp(model.trial_speed_sd * rng.standard_normal())
    t_now = 0.0
    dt_nom = 1.0 / model.rate_hz
    next_sample = 0.0
    err = rng.normal(0.0, model.start_error_px, 2)
    prev_end = None
    for k, stroke in enumerate(strokes):
        pts = np.asarray(stroke, float)
        if scale_about is not None:
            c = np.asarray(scale_about, float)
            pts = c + (pts - c) * np.array([params.size_x, params.size_y])
        path = resample(pts, 1.0)
        if prev_end is not None:
            gap = float(np.linalg.norm(path[0] - prev_end))
            t_now += model.lift_s + gap / (2.0 * vmax)
            next_sample = max(next_sample, t_now)
            err = rng.normal(0.0, model.start_error_px, 2)
        v = _speed_profile(path, vmax, model.kappa0, model.ramp_px)
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        t_path = t_now + np.concatenate([[0.0], np.cumsum(seg / (0.5 * (v[1:] + v[:-1])))])
        t_end = t_path[-1]
        # sample times: ~50 Hz with jitter, first sample at touch-down, last at lift
        n_max = int(math.ceil(max(0.0, t_end - next_sample) / (0.2 * dt_nom))) + 2
        n_est = min(n_max, int(math.ceil(max(0.0, t_end - next_sample) / dt_nom * 1.5)) + 4)
        steps = dt_nom * np.maximum(0.2, 1.0 + model.rate_jitter * rng.standard_normal(n_est))
        times = next_sample + np.concatenate([[0.0], np.cumsum(steps)])
        while times[-1] < t_end:  # rare: the jitter ran slow; draw more
            more = dt_nom * np.maximum(0.2, 1.0 + model.rate_jitter * rng.standard_normal(n_est))
            times = np.concatenate([times, times[-1] + np.cumsum(more)])
        times = np.append(times[times < t_end], t_end)
        px = np.interp(times, t_path, path[:, 0])
        py = np.interp(times, t_path, path[:, 1])
        vs = np.interp(times, t_path, v)
        # Ornstein–Uhlenbeck tracking error, exact discretisation between the (uneven) samples:
        # e_i = a_i e_{i-1} + sqrt(1 - a_i^2) sd_i z_i with a_i = exp(-Δt_i / τ)
        sd = params.noise * np.sqrt(vs / model.v_ref_px_s)
        a = np.exp(-np.diff(times) / model.tau_err_s)
        b = (np.sqrt(1.0 - a * a) * sd[1:]).tolist()
        z = rng.standard_normal((len(times) - 1, 2))
        ex, ey = float(err[0]), float(err[1])
        exs, eys = [ex], [ey]
        for ai, bi, zx, zy in zip(a.tolist(), b, z[:, 0].tolist(), z[:, 1].tolist()):
            ex = ai * ex + bi * zx
            ey = ai * ey + bi * zy
            exs.append(ex)
            eys.append(ey)
        e = np.column_stack([exs, eys])
        ts.append(times)
        xs.append(px + e[:, 0] + offset[0])
        ys.append(py + e[:, 1] + offset[1])
        ks.append(np.full(len(times), float(k)))
        t_now = t_end
        next_sample = t_end + dt_nom
        prev_end = path[-1]
    return {"t": np.concatenate(ts), "x": np.concatenate(xs), "y": np.concatenate(ys), "stroke": np.concatenate(ks)}


def simulate_trial(model: WriterModel, participant_seed: int, posture: str, figure_name: str,
                   trial_seed: int, practice: int = 0, displacement=(0.0, 380.0)) -> dict[str, float]:
    """Metrics of one virtual trial without an engine (the same writer and metrics a run uses).

    For fast checks of the analysis over many simulated studies; a run goes
    through the touchscreen device and the method instead, with the same
    numbers for the same seeds.
    """
    from softlab_plugins.methods.fingerpen.figures import figure
    from softlab_plugins.methods.fingerpen.metrics import trial_metrics

    fig = figure(figure_name)
    params = writer_params(model, participant_seed, posture, practice)
    rng = np.random.default_rng([int(trial_seed), 0x70C4])
    if fig.kind == "word":
        bx, by, bw, bh = fig.box
        cols = write_strokes(fig.strokes, params, model, rng, scale_about=(bx + bw / 2, by + bh / 2))
        return trial_metrics(cols, fig.name, (0.0, 0.0))
    cols = write_strokes(fig.strokes, params, model, rng, offset=tuple(displacement))
    return trial_metrics(cols, fig.name, tuple(displacement))

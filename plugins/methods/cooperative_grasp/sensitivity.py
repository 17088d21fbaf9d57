"""Gain sensitivity of the SP/EP force controller on a lumped elastic contact (a bench check, not the transport world).

The plate is pressed on a box that a person holds: the person's arm, wrist
and the rubber pad act as springs in series, lumped per axis of the patch
frame (human arm-hand impedance: a few hundred N/m in translation, a few
N·m/rad in rotation). The plate-on-object wrench is ``K ⊙ e`` where ``e`` is
the plate's small displacement relative to where the person holds the box.
The person then moves the box (a minimum-jerk transport along the plate's y,
a wrist tilt about x and a twist about z, and a pulsing push along z); the
robot follows the controller's twist through a first-order velocity lag.

Assumptions (why it is a check and not a simulator): linear springs with no
friction caps and no lift-off, so the wrench always follows the displacement;
the metrics count the time each contact condition *would* be violated with
the true friction (μ'_s, μ'_t unscaled): normal force out of [f_min, f_max],
force outside the cone, a corner pressure ≤ 0 (Eq. 4.9), torsion past its
limit. The physics of slip and partial lift-off are in the transport world.
"""

from __future__ import annotations

import math

import numpy as np

#: stiffness of the lumped contact per patch-frame axis: x, y (N/m), z (N/m), tilt x, y (N·m/rad), twist (N·m/rad)
STIFFNESS = (600.0, 600.0, 800.0, 8.0, 8.0, 3.0)


def _min_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _min_jerk_rate(s: float) -> float:
    if s <= 0.0 or s >= 1.0:
        return 0.0
    return 30 * s**2 - 60 * s**3 + 30 * s**4


def human_twist(t: float, duration: float = 5.0, distance: float = 0.5, tilt: float = math.radians(15), twist: float = math.radians(10)):
    """The box's twist the person imposes (patch frame, m/s and rad/s): transport along y, tilt about x, twist about z."""
    s = t / duration
    g = _min_jerk_rate(s) / duration
    push = 0.01 * 2 * math.pi * 0.5 * math.cos(2 * math.pi * 0.5 * t)  # ±1 cm of arm push at 0.5 Hz
    return (0.0, distance * g, push, tilt * g, 0.0, twist * g)


def simulate(options, method: str, seconds: float = 6.0, lag_s: float = 0.03, stiffness=STIFFNESS, f0: float | None = None, seed: int = 0) -> dict:
    """Run the controller against the lumped contact; return the violation times (s) and motion figures.

    ``options``: ControllerOptions; ``method``: "sp" | "ep"; ``lag_s``: the
    robot's velocity-loop time constant; ``f0``: initial normal force (N,
    default mid-band). Deterministic for a given seed (sensor noise).
    """
    from softlab.analysis.sparc import sparc
    from softlab_plugins.methods.cooperative_grasp.contact import torsional_friction_length
    from softlab_plugins.methods.cooperative_grasp.controller import ForceController

    ctrl = ForceController(options, method, options.rate_hz)
    dt = ctrl.dt
    k = np.asarray(stiffness, dtype=float)
    f0 = 0.5 * (options.f_min + options.f_max) if f0 is None else float(f0)
    e = np.zeros(6)
    e[2] = f0 / k[2]
    v_robot = np.zeros(6)
    rng = np.random.default_rng(seed)
    noise = rng.normal(size=(int(seconds / dt) + 1, 6)) * ([options.ft_noise_force] * 3 + [options.ft_noise_torque] * 3)
    mu_true = options.mu_s
    patch = options.contact_patch()
    mu_t_true = options.mu_t if options.mu_t is not None else torsional_friction_length(options.mu_s, patch)
    ginv = np.linalg.inv(patch.gram())
    verts = patch.vertices
    # sample points for the detached fraction of the patch (p <= 0): an 11 x 11 grid over its bounding box
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 11), np.linspace(lo[1], hi[1], 11))
    inside = np.ones(gx.shape, dtype=bool)
    for j in range(len(verts)):
        (ax, ay), (bx, by) = verts[j], verts[(j + 1) % len(verts)]
        inside &= (bx - ax) * (gy - ay) - (by - ay) * (gx - ax) >= -1e-12
    gx, gy = gx[inside], gy[inside]
    t_band = t_slip = t_lift = t_twist = 0.0
    max_detached = 0.0
    speeds, vs = [], []
    n = int(round(seconds / dt))
    alpha = dt / (lag_s + dt)
    for i in range(n):
        t = i * dt
        w = k * e  # plate on object
        f_n, f_t, m_z = w[2], math.hypot(w[0], w[1]), w[5]
        p0, a, b = ginv @ (w[2], -w[4], w[3])
        p = p0 + a * gx + b * gy
        detached = float(np.mean(p <= 0.0))
        max_detached = max(max_detached, detached)
        t_band += dt * (not options.f_min <= f_n <= options.f_max)
        t_slip += dt * (f_t > mu_true * max(f_n, 0.0))
        t_lift += dt * (float(np.min(p0 + a * verts[:, 0] + b * verts[:, 1])) <= 0.0)
        t_twist += dt * (abs(m_z) > mu_t_true * max(f_n, 0.0))
        cmd = ctrl.step(-w + noise[i], (0.0, 0.0, 1.0), stamp=t)
        v_robot += alpha * (cmd - v_robot)  # first-order velocity loop
        e += (v_robot - np.asarray(human_twist(t))) * dt
        speeds.append(math.sqrt(v_robot[0] ** 2 + v_robot[1] ** 2 + v_robot[2] ** 2))
        vs.append(v_robot.copy())
    v = np.array(vs)
    jerk = np.diff(v[:, :3], n=2, axis=0) / dt**2
    return {
        "t_band": t_band,  # s with f_n outside [f_min, f_max]
        "t_slip": t_slip,  # s with the force outside the true friction cone
        "t_lift": t_lift,  # s with a corner pressure <= 0 (Eq. 4.9 violated somewhere)
        "max_detached": max_detached,  # largest fraction of the patch with p <= 0
        "t_twist": t_twist,  # s with the torsion past the true torsional limit
        "v_peak": float(np.max(speeds)),
        "jerk_rms": float(np.sqrt(np.mean(np.sum(jerk**2, axis=1)))),
        "sparc": float(sparc(np.asarray(speeds), 1.0 / dt)[0]) if max(speeds) > 0 else 0.0,
    }


#: the default sweep: parameter -> values, each varied alone around the defaults
DEFAULT_SWEEP = {
    "k_f": (0.0125, 0.025, 0.05, 0.1, 0.2),
    "k_m_sp": (0.25, 0.5, 1.0, 2.0, 4.0),
    "k_m_ep": (0.75, 1.5, 3.0, 6.0, 12.0),
    "k_mb": (4.2e-5, 8.3e-5, 1.67e-4, 3.3e-4, 6.7e-4),
    "c_s": (0.4, 0.55, 0.7, 0.85, 1.0),
}


def sweep(base, params: dict[str, tuple] | None = None, methods=("sp", "ep"), seconds: float = 6.0) -> list[dict]:
    """Vary each parameter alone around ``base`` (ControllerOptions); one row per (parameter, value, method)."""
    rows = []
    for name, values in (params or DEFAULT_SWEEP).items():
        for value in values:
            opts = base.model_copy(update={name: value})
            type(base).model_validate(opts.model_dump())  # refuse values the model would refuse
            for method in methods:
                if (name == "k_m_sp" and method == "ep") or (name in ("k_m_ep", "k_mb") and method == "sp"):
                    continue
                rows.append({"param": name, "value": value, "method": method, **simulate(opts, method, seconds)})
    return rows

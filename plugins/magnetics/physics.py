"""Magnetic elements as point dipoles (thesis ch. 2): field, force, torque, energy, moments, U-core, funnels.

Pure, vectorised numpy functions in SI units (m, A, T, A·m², N, N·m, J).
Vectors have shape ``(..., 3)`` and broadcast over the leading axes.

Convention (the thesis's ``r = p2 - p1`` under Eq. 2.5, stated once for all
functions): ``r`` is the position of dipole 2 relative to dipole 1; ``B`` is
the field of dipole 1 at dipole 2; ``F`` and ``tau`` act on dipole 2.
By Newton's third law the force on dipole 1 is ``-F``; its torque is
``dipole_torque(m2, m1, -r)`` (not ``-tau``: the torques balance the moment of
the forces, ``tau1 + tau2 + r x F2 = 0``).

Public functions check their input (finite numbers, three components, a
non-zero separation, positive sizes) and raise :class:`SoftlabError`; the
``*_kernel`` functions do the arithmetic only and assume checked input (a
simulation that checked its state once calls them in its inner loop). A
public function never returns inf or NaN: a result that overflows is an error.

Equations (docs/ch2_magnetics.md derives them and lists the thesis's typos):
Eq. 2.3 field, Eq. 2.4 force ``F = grad(m2·B1)``, Eq. 2.5 torque
``tau = m2 x B1``, ``U = -m2·B1``; Eq. 2.6 ``M_r = B_r / mu0`` (moments of
permanent magnets and electromagnet cores); §2.2.2 U-core gap field and
force; Eq. 2.1 the funnel step (the neighbour of least energy) and Eq. 2.2
the damped dynamics ``F - beta v = M a``.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from softlab.errors import SoftlabError

MU0 = 4e-7 * np.pi  # vacuum permeability (H/m), the classical value facts.md uses
_K = MU0 / (4.0 * np.pi)  # mu0 / 4 pi = 1e-7


# -- input checks (the public boundary) ---------------------------------------------------------


def _numbers(x, name: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise SoftlabError(f"{name} must be numbers, got {x!r}") from None
    if not np.isfinite(a).all():
        raise SoftlabError(f"{name} must be finite numbers (no NaN or inf)")
    return a


def _vectors(x, name: str) -> np.ndarray:
    a = _numbers(x, name)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise SoftlabError(f"{name} must have 3 components (x, y, z) on its last axis, got shape {a.shape}")
    return a


def _positive(x, name: str, unit: str) -> np.ndarray:
    a = _numbers(x, name)
    if not (a > 0).all():
        raise SoftlabError(f"{name} must be positive ({unit}), got {np.min(a):g}")
    return a


def _non_negative(x, name: str, unit: str) -> np.ndarray:
    a = _numbers(x, name)
    if not (a >= 0).all():
        raise SoftlabError(f"{name} must be zero or positive ({unit}), got {np.min(a):g}")
    return a


def _separation(r, name: str = "r") -> np.ndarray:
    r = _vectors(r, name)
    if not (np.einsum("...i,...i->...", r, r) > 0).all():
        raise SoftlabError(f"{name} must not be zero: two dipoles cannot sit at the same point (m)")
    return r


def _compatible(**arrays: np.ndarray) -> None:
    """The arrays broadcast together (shapes (..., 3) with compatible leading axes), or a SoftlabError."""
    try:
        np.broadcast_shapes(*(a.shape for a in arrays.values()))
    except ValueError:
        shapes = ", ".join(f"{k} {a.shape}" for k, a in arrays.items())
        raise SoftlabError(f"the shapes do not broadcast together: {shapes}") from None


def _finite_result(compute: Callable[[], np.ndarray], what: str) -> np.ndarray:
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # checked just below, and said once
        a = compute()
    if not np.isfinite(a).all():
        raise SoftlabError(f"{what} overflows (inf or NaN): the separation is too small or the moments too large for floats")
    return a


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


# -- kernels: arithmetic only, input assumed checked ----------------------------------------------


def dipole_field_kernel(m1: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Eq. 2.3 without checks: ``B = mu0/4pi [3 r (m1·r)/r^5 - m1/r^3]`` (T)."""
    inv_r2 = 1.0 / _dot(r, r)
    inv_r3 = inv_r2 * np.sqrt(inv_r2)
    mr = _dot(m1, r)
    return _K * inv_r3[..., None] * (3.0 * (mr * inv_r2)[..., None] * r - m1)


def dipole_force_kernel(m1: np.ndarray, m2: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Eq. 2.4 without checks: force on dipole 2 (N).

    ``F = 3 mu0/(4 pi r^5) [(m1·m2) r + (m1·r) m2 + (m2·r) m1 - 5 (m1·r)(m2·r) r / r^2]``.
    """
    inv_r2 = 1.0 / _dot(r, r)
    k = 3.0 * _K * inv_r2 * inv_r2 * np.sqrt(inv_r2)
    a = _dot(m1, r)
    b = _dot(m2, r)
    c = _dot(m1, m2) - 5.0 * a * b * inv_r2
    return k[..., None] * (c[..., None] * r + a[..., None] * m2 + b[..., None] * m1)


# -- dipole-dipole interaction (Eqs. 2.3-2.5) ---------------------------------------------------


def dipole_field(m1, r) -> np.ndarray:
    """Field (T) of dipole ``m1`` (A·m²) at ``r`` (m) relative to it, Eq. 2.3.

    ``B1(r) = mu0/4pi [3 r (m1·r)/r^5 - m1/r^3]``: with the module's
    convention, the field of dipole 1 at dipole 2. Shapes ``(..., 3)``.
    """
    m1 = _vectors(m1, "m1")
    r = _separation(r)
    _compatible(m1=m1, r=r)
    return _finite_result(lambda: dipole_field_kernel(m1, r), "the field")


def dipole_force(m1, m2, r) -> np.ndarray:
    """Force (N) of dipole 1 on dipole 2, Eq. 2.4: ``F = -grad U = grad(m2·B1)``.

    ``r`` (m) is dipole 2's position relative to dipole 1; moments in A·m².
    Attractive for coaxial, parallel moments (F points from 2 back to 1).
    The force on dipole 1 is ``-F`` (Newton's third law).
    """
    m1 = _vectors(m1, "m1")
    m2 = _vectors(m2, "m2")
    r = _separation(r)
    _compatible(m1=m1, m2=m2, r=r)
    return _finite_result(lambda: dipole_force_kernel(m1, m2, r), "the force")


def dipole_torque(m1, m2, r) -> np.ndarray:
    """Torque (N·m) on dipole 2 about its own centre, Eq. 2.5: ``tau = m2 x B1(r)``."""
    m2 = _vectors(m2, "m2")
    b = dipole_field(m1, r)
    _compatible(m2=m2, field=b)
    return np.cross(m2, b)


def dipole_energy(m1, m2, r) -> np.ndarray:
    """Potential energy (J) of dipole 2 in dipole 1's field: ``U = -m2·B1(r)`` (symmetric in 1 and 2)."""
    m2 = _vectors(m2, "m2")
    b = dipole_field(m1, r)
    _compatible(m2=m2, field=b)
    return -_dot(m2, b)


def dipole_wrench(m1, m2, r) -> tuple[np.ndarray, np.ndarray]:
    """``(F, tau)`` on dipole 2, the wrench ``w = [F, tau]'`` of §2.2.1, checked once."""
    m1 = _vectors(m1, "m1")
    m2 = _vectors(m2, "m2")
    r = _separation(r)
    _compatible(m1=m1, m2=m2, r=r)
    force = _finite_result(lambda: dipole_force_kernel(m1, m2, r), "the force")
    torque = np.cross(m2, _finite_result(lambda: dipole_field_kernel(m1, r), "the field"))
    return force, torque


# -- moments (Eq. 2.6) --------------------------------------------------------------------------


def magnetisation(br) -> np.ndarray:
    """Remanent magnetisation ``M_r = B_r / mu0`` (A/m) from the remanence ``B_r`` (T), Eq. 2.6."""
    return _non_negative(br, "core/magnet remanence B_r", "T") / MU0


def electromagnet_moment(turns, current, area, core_br=0.0, core_volume=0.0) -> np.ndarray:
    """Moment magnitude (A·m², signed by the current) of a single-coil electromagnet, §2.2.1 and Eq. 2.6.

    ``m_e = m_s + m_c``: the solenoid's ``N i S`` (the thesis prints it as
    ``m_c``: a typo, ``m_s`` is the solenoid) plus the core's ``M_r V`` with
    ``M_r = B_r / mu0``. The thesis's conservative estimate takes the core's
    magnetisation at its remanence; a soft core follows its coil, so its part
    takes the current's sign (and stays positive at ``i = 0``, the remanence
    that "lasts" when the coil is off, §2.1.1). facts.md: N = 1200,
    i = 0.41 A, S = 133 mm² → 0.065436 A·m² without a core.
    """
    n = _positive(turns, "turns", "number of windings")
    i = _numbers(current, "current")
    s = _positive(area, "coil area", "m²")
    v = _non_negative(core_volume, "core volume", "m³")
    core = magnetisation(core_br) * v
    return n * i * s + np.where(i < 0, -1.0, 1.0) * core


def cylinder_moment(br, diameter, height) -> np.ndarray:
    """Moment (A·m²) of an axially magnetised cylinder: ``(B_r / mu0) pi d² h / 4``, Eq. 2.6 and ``m = M V``.

    facts.md: N52 (the thesis takes B_r = 1 T), d = 10 mm, h = 5 mm → 0.3125 A·m².
    """
    d = _positive(diameter, "diameter", "m")
    h = _positive(height, "height", "m")
    return magnetisation(br) * (np.pi * d * d / 4.0) * h


def box_moment(br, a, b, c) -> np.ndarray:
    """Moment (A·m²) of a block magnet of sides a, b, c (m): ``(B_r / mu0) a b c``."""
    return magnetisation(br) * _positive(a, "side a", "m") * _positive(b, "side b", "m") * _positive(c, "side c", "m")


# -- U-core electromagnet and a soft plate (§2.2.2) ---------------------------------------------


def ucore_field(turns, current, gap) -> np.ndarray:
    """Gap field (T) of a U-core over a soft plate: ``B_g = mu0 N i / (2 l_g)`` (§2.2.2).

    Ampère's law around core and plate crosses the air gap twice (one per
    pole) and the core's permeability is taken as infinite. Valid while the
    gap is small beside the pole face (no fringing, no saturation).
    """
    n = _positive(turns, "turns", "number of windings")
    i = _numbers(current, "current")
    lg = _positive(gap, "gap", "m")
    return MU0 * n * i / (2.0 * lg)


def ucore_force(turns, current, gap_area, gap) -> np.ndarray:
    """Attraction (N) of the U-core on the soft plate: ``F = mu0 N² i² A_g / (4 l_g²)`` (§2.2.2).

    Maxwell's stress ``B_g² / (2 mu0)`` on each of the two pole faces of area
    ``A_g`` (m²): ``2 A_g B_g² / (2 mu0)``. facts.md: N = 1200, i = 0.41 A,
    A_g = 1 cm², l_g = 8 cm → 1.1882289e-3 N.
    """
    a = _positive(gap_area, "gap area", "m²")
    bg = ucore_field(turns, current, gap)
    return a * bg * bg / MU0


def ucore_lift_gap(turns, current, gap_area, mass, g=9.81) -> np.ndarray:
    """The gap (m) at which the U-core's force equals the weight ``m g``: ``l_g = N |i| sqrt(mu0 A_g / (4 m g))``.

    facts.md: N = 1200, i = 0.41 A, A_g = 1 cm², 25 g → about 5.57 mm. Closer
    than this the plate is lifted (a zero current lifts nothing: gap 0).
    """
    n = _positive(turns, "turns", "number of windings")
    i = _numbers(current, "current")
    a = _positive(gap_area, "gap area", "m²")
    weight = _positive(mass, "mass", "kg") * _positive(g, "g", "m/s²")
    return n * np.abs(i) * np.sqrt(MU0 * a / (4.0 * weight))


# -- funnels (Eq. 2.1) --------------------------------------------------------------------------

# The 26 neighbours of a cubic lattice, as unit vectors: the default neighbourhood I(p) of Eq. 2.1.
_LATTICE = np.array([(x, y, z) for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1) if (x, y, z) != (0, 0, 0)], dtype=float)
NEIGHBOUR_DIRECTIONS = _LATTICE / np.linalg.norm(_LATTICE, axis=1, keepdims=True)


class FunnelStep(NamedTuple):
    """One step of Eq. 2.1: the candidates (index 0 is the current point), their energies, the chosen one."""

    candidates: np.ndarray  # (n, 3) m
    energy: np.ndarray  # (n,) J; +inf for candidates inside the contact distance
    index: int  # argmin; 0 means the point stays (the funnel's tip or a local minimum)

    @property
    def next(self) -> np.ndarray:
        return self.candidates[self.index]


def _funnel_energies(cands, m_moving, m_fixed, fixed_at, contact):
    r = cands - fixed_at
    inside = np.sqrt(_dot(r, r)) < contact
    safe = np.where(inside[:, None], contact, r)  # never evaluated at r = 0; masked below
    u = -_dot(m_moving, dipole_field_kernel(m_fixed, safe))
    return np.where(inside, np.inf, u)


def funnel_step(p, m_moving, m_fixed, step, fixed_at=(0.0, 0.0, 0.0), contact=None, directions=None) -> FunnelStep:
    """Eq. 2.1: the point of least energy ``U = -m_moving·B_fixed(p - fixed_at)`` in the neighbourhood of ``p``.

    The thesis's §2.1.2 names the moving magnet C1 and the fixed one C2 at
    the origin (the other way round from §2.2.1); here the names say which
    is which. The neighbourhood is ``p`` itself and ``p + step·u`` for the
    unit vectors ``directions`` (default: the 26 lattice neighbours); the
    moving dipole keeps its orientation. Candidates closer than ``contact``
    (m; default ``step``) to the fixed dipole are excluded: real magnets
    touch before their centres meet, and the dipole energy diverges there.
    """
    p = _vectors(p, "p")
    if p.shape != (3,):
        raise SoftlabError(f"p must be one point (3 components), got shape {p.shape}")
    m_moving = _vectors(m_moving, "m_moving")
    m_fixed = _vectors(m_fixed, "m_fixed")
    fixed_at = _vectors(fixed_at, "fixed_at")
    if fixed_at.shape != (3,) or m_moving.shape != (3,) or m_fixed.shape != (3,):
        raise SoftlabError("m_moving, m_fixed and fixed_at must be single vectors (3 components) for a funnel")
    step = float(_positive(step, "step", "m"))
    contact = step if contact is None else float(_positive(contact, "contact distance", "m"))
    dirs = NEIGHBOUR_DIRECTIONS if directions is None else _vectors(directions, "directions").reshape(-1, 3)
    norms = np.linalg.norm(dirs, axis=1, keepdims=True)
    if not (norms > 0).all():
        raise SoftlabError("directions must not contain a zero vector")
    cands = np.vstack([p, p + step * dirs / norms])
    energy = _finite_energy(_funnel_energies(cands, m_moving, m_fixed, fixed_at, contact))
    return FunnelStep(cands, energy, int(np.argmin(energy)))


def _finite_energy(u: np.ndarray) -> np.ndarray:
    if np.isnan(u).any() or (np.isinf(u) & (u < 0)).any():
        raise SoftlabError("the energy overflows: the moments are too large for floats")
    return u


def funnel_path(p0, m_moving, m_fixed, step, max_steps=1000, fixed_at=(0.0, 0.0, 0.0), contact=None, directions=None) -> np.ndarray:
    """Iterate Eq. 2.1 from ``p0`` (m) until the point stays (the funnel's tip) or ``max_steps``: (k, 3) points.

    The sequence of funnels of Fig. 2.1; the last point is where the moving
    magnet stops (next to the fixed one, within ``contact + step``, when the
    funnel leads there).
    """
    max_steps = int(_positive(max_steps, "max_steps", "steps"))
    path = [_vectors(p0, "p0")]
    for _ in range(max_steps):
        s = funnel_step(path[-1], m_moving, m_fixed, step, fixed_at, contact, directions)
        if s.index == 0:
            break
        path.append(s.next)
    return np.array(path)


# -- damped dynamics (Eq. 2.2) ------------------------------------------------------------------


def _inertia(x, name: str, positive: bool) -> np.ndarray:
    a = _numbers(x, name)
    if a.ndim == 0:
        ok = a > 0 if positive else a >= 0
        if not ok:
            raise SoftlabError(f"{name} must be {'positive' if positive else 'zero or positive'}, got {float(a):g}")
        return a
    if a.shape != (3, 3) or not np.allclose(a, a.T, rtol=1e-9, atol=0.0):
        raise SoftlabError(f"{name} must be a number or a symmetric 3x3 tensor, got shape {a.shape}")
    eig = np.linalg.eigvalsh(a)
    if not ((eig > 0).all() if positive else (eig >= -1e-12 * max(1.0, float(np.max(np.abs(eig))))).all()):
        raise SoftlabError(f"{name} must be {'positive definite' if positive else 'positive semi-definite'}")
    return a


def dynamics_step_kernel(p, v, force, mass, damping, dt):
    """One step of Eq. 2.2, ``M a = F - beta v``, without checks: ``(p', v')``.

    Semi-implicit Euler with the damping taken implicitly,
    ``(M + dt beta) v' = M v + dt F(p)``, ``p' = p + dt v'``: stable for any
    damping and time step (a stiff damper does not blow up).
    """
    if np.ndim(mass) == 0 and np.ndim(damping) == 0:
        v_next = (mass * v + dt * force) / (mass + dt * damping)
    else:
        mm = mass * np.eye(3) if np.ndim(mass) == 0 else mass
        bb = damping * np.eye(3) if np.ndim(damping) == 0 else damping
        a_inv = np.linalg.inv(mm + dt * bb)
        v_next = (v @ mm.T + dt * force) @ a_inv.T
    return p + dt * v_next, v_next


def dynamics_step(p, v, force, mass, damping, dt):
    """One checked step of Eq. 2.2 (m, m/s, N; mass kg or a 3x3 inertia tensor, damping N·s/m or 3x3)."""
    p = _vectors(p, "p")
    v = _vectors(v, "v")
    force = _vectors(force, "force")
    _compatible(p=p, v=v, force=force)
    mass = _inertia(mass, "mass", positive=True)
    damping = _inertia(damping, "damping", positive=False)
    dt = float(_positive(dt, "dt", "s"))
    return dynamics_step_kernel(p, v, force, mass, damping, dt)


class Trajectory(NamedTuple):
    """An integration of Eq. 2.2: times (n,), positions and velocities (n, ..., 3), first contact step (...) or -1."""

    t: np.ndarray
    p: np.ndarray
    v: np.ndarray
    contact_step: np.ndarray


def _first_hit(p, d, centre, radius):
    """Fraction s in [0, 1] where the segment p + s d first enters the ball (centre, radius); inf if it does not."""
    w = p - centre
    a = _dot(d, d)
    b = _dot(w, d)
    c = _dot(w, w) - radius * radius
    disc = b * b - a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(a > 0, (-b - np.sqrt(np.maximum(disc, 0.0))) / np.where(a > 0, a, 1.0), np.inf)
    hit = (disc >= 0) & (s >= 0) & (s <= 1) | (c <= 0)
    return np.where(c <= 0, 0.0, np.where(hit, s, np.inf))


def integrate_dynamics(
    p0,
    v0,
    m_moving,
    m_fixed,
    mass,
    damping,
    dt,
    steps,
    fixed_at=(0.0, 0.0, 0.0),
    contact=1e-3,
    extra_force: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    record_every: int = 1,
) -> Trajectory:
    """Integrate Eq. 2.2 for a dipole ``m_moving`` moving in the field of ``m_fixed`` at ``fixed_at``.

    ``F`` is Eq. 2.4 with dipole 1 the fixed magnet and dipole 2 the moving
    one (``r = p - fixed_at``) plus ``extra_force(p, v)`` (N; e.g. a finger's
    elastic return), ``beta`` and ``M`` as in :func:`dynamics_step`. The
    moving dipole keeps its orientation (its torque is taken by the
    structure it is embedded in). A trajectory stops at contact: when a step
    would bring the centres closer than ``contact`` (m), the point is put
    where its segment meets that sphere, its velocity set to zero and it stays
    (``contact_step`` records the step). Leading axes of ``p0``/``v0`` are
    independent trajectories (a Monte-Carlo batch). ``record_every`` keeps
    every k-th step (and the last) in ``t``, ``p`` and ``v``: a large batch
    over many steps need not hold every state in memory.
    """
    p = _vectors(p0, "p0")
    v = _vectors(v0, "v0")
    _compatible(p0=p, v0=v)
    p, v = (np.broadcast_to(a, np.broadcast_shapes(p.shape, v.shape)).copy() for a in (p, v))
    m_moving = _vectors(m_moving, "m_moving")
    m_fixed = _vectors(m_fixed, "m_fixed")
    centre = _vectors(fixed_at, "fixed_at")
    _compatible(p0=p, m_moving=m_moving, m_fixed=m_fixed, fixed_at=centre)
    mass = _inertia(mass, "mass", positive=True)
    damping = _inertia(damping, "damping", positive=False)
    dt = float(_positive(dt, "dt", "s"))
    steps = int(_positive(steps, "steps", "steps"))
    contact = float(_positive(contact, "contact distance", "m"))
    every = float(_positive(record_every, "record_every", "steps"))
    if every != int(every):
        raise SoftlabError(f"record_every must be a whole number of steps, got {record_every!r}")
    every = int(every)
    r0 = p - centre
    if not (np.sqrt(_dot(r0, r0)) > contact).all():
        raise SoftlabError(f"p0 must start farther than the contact distance ({contact:g} m) from the fixed magnet")
    batch = p.shape[:-1]
    ks, ps, vs = [0], [p], [v]
    contact_step = np.full(batch, -1, dtype=int)
    active = np.ones(batch, dtype=bool)
    for k in range(1, steps + 1):
        force = dipole_force_kernel(m_fixed, m_moving, p - centre)
        if extra_force is not None:
            force = force + _vectors(extra_force(p, v), "extra_force(p, v)")
        p_new, v_new = dynamics_step_kernel(p, v, force, mass, damping, dt)
        s = _first_hit(p, p_new - p, centre, contact)
        hit = active & np.isfinite(s)
        s = np.where(hit, s, 0.0)  # inf * 0 would be NaN in the branch np.where discards
        p_new = np.where(hit[..., None], p + s[..., None] * (p_new - p), p_new)
        v_new = np.where(hit[..., None], 0.0, v_new)
        contact_step = np.where(hit, k, contact_step)
        active = active & ~hit
        p = np.where(active[..., None] | hit[..., None], p_new, p)
        v = np.where(active[..., None], v_new, 0.0)
        if not np.isfinite(p).all():
            raise SoftlabError("the dynamics diverged (inf/NaN): reduce dt or check mass and damping")
        done = not active.any()
        if k % every == 0 or done or k == steps:
            ks.append(k)
            ps.append(p)
            vs.append(v)
        if done:
            break
    return Trajectory(dt * np.array(ks, dtype=float), np.array(ps), np.array(vs), contact_step)

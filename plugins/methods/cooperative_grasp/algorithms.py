"""Algorithms 1 (Single Point) and 2 (Extended Patch) of thesis §4.3, and the reference twist ξ_d = K_c e_c.

Inputs follow contact.py's conventions: the contact wrench ``[f, m]`` is the
wrench the plate applies to the object at the patch origin C, in the patch
frame (z along the plate's outward normal, x and y along its edges); ``n`` is
the unit contact normal pointing from the plate into the object, so
``f_n = f·n > 0`` while the plate pushes. Outputs are the correction terms
``e_f`` (N) and ``e_m`` (N·m) in the same frame; ``ξ_d = K_c e_c`` turns them
into the reference twist (m/s, rad/s).

Where softlab departs from the algorithms as printed (docs/ch4_science.md has
the reasons):

- every friction limit acts on the magnitude, whichever way the force or
  torque points (Alg. 2 line 11 tests ``m_cz < μ_t f_n`` and would never
  correct a negative torsion);
- the friction-limit terms oppose the excess, like ``e_n`` (which moves the
  plate back when f_n > f_max), ``e_m = -m_c`` (Alg. 1) and
  ``e_mb = -k_mb |p_min| b`` (Alg. 2): ``e_t = -(f_t - μ_s f_n⁺) t`` and
  ``e_mz = -(|m_z| - μ_t f_n⁺) sign(m_z) n``. The printed algorithms add these
  two along t and along m_z, which would drive the tangential force and the
  torsion further past their limits under a positive diagonal K_c;
- the torsional limit uses ``f_n = f·n`` (Alg. 2), not ``f_cz`` (§4.3.2's
  text); the two are equal when n is the patch's z axis;
- ``f_n⁺ = max(f_n, 0)``: with the plate pulling, the cone is empty and the
  whole tangential force (torsion) is excess;
- ``t`` (``b``) is undefined when the tangential force (moment) vanishes; the
  term it directs is then zero. With ``p_min ≤ 0`` and no tangential moment the
  patch is lifting off as a whole (f_z ≤ 0) and ``e_n`` restores contact.

The ``_sp_kernel``/``_ep_kernel`` functions are the same algorithms on plain
floats: the 1 kHz controller calls them directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


from softlab.lazyimport import module
from softlab.errors import SoftlabError
from softlab_plugins.methods.cooperative_grasp.contact import (
    TANGENTIAL_EPS,
    Patch,
    _vec,
    rectangle_patch,
    section_modulus,
    unit_normal,
)

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy


@dataclass(frozen=True)
class Correction:
    """Result of Alg. 1 or 2: the correction ``e_c = [e_f, e_m]`` and what it was computed from."""

    e_f: np.ndarray  # (3,) N
    e_m: np.ndarray  # (3,) N·m
    f_n: float  # normal force f·n (N)
    f_t: float  # tangential force magnitude (N)
    m_n: float  # torsion m·n (N·m)
    p_min: float  # smallest vertex pressure (Pa); nan for SP without a patch

    @property
    def e_c(self) -> np.ndarray:
        return np.concatenate([self.e_f, self.e_m])


# --------------------------------------------------------------------------
# validation


def effective_friction(mu_estimate: float, safety: float) -> float:
    """μ = c μ' (footnote 2 of §4.3.1): the estimated coefficient times the safety coefficient c ∈ (0, 1]."""
    check_friction(mu_estimate, "mu")
    check_safety(safety, "c")
    return float(mu_estimate) * float(safety)


def check_friction(mu: float, what: str = "mu_s") -> float:
    mu = float(mu)
    if not (math.isfinite(mu) and mu > 0):
        raise SoftlabError(f"{what} must be a positive friction coefficient, got {mu:g}")
    return mu


def check_safety(c: float, what: str = "c_s") -> float:
    c = float(c)
    if not (math.isfinite(c) and 0.0 < c <= 1.0):
        raise SoftlabError(f"{what} must lie in (0, 1], got {c:g}", hint="a safety coefficient scales the estimated friction down")
    return c


def check_force_band(f_min: float, f_max: float) -> tuple[float, float]:
    f_min, f_max = float(f_min), float(f_max)
    if not (math.isfinite(f_min) and math.isfinite(f_max)):
        raise SoftlabError("f_min and f_max must be finite (N)")
    if f_min <= 0:
        raise SoftlabError(f"f_min must be positive (N), got {f_min:g}", hint="f_min keeps the plate pressing on the object")
    if f_min >= f_max:
        raise SoftlabError(f"f_min must be below f_max, got f_min={f_min:g} N, f_max={f_max:g} N")
    return f_min, f_max


# --------------------------------------------------------------------------
# kernels on plain floats (the controller's hot path)


def _sp_kernel(fx, fy, fz, mx, my, mz, nx, ny, nz, f_min, f_max, mu_s):
    """Alg. 1 on floats. Returns (efx, efy, efz, emx, emy, emz, f_n, f_t, m_n)."""
    f_n = fx * nx + fy * ny + fz * nz
    tx, ty, tz = fx - f_n * nx, fy - f_n * ny, fz - f_n * nz
    f_t = math.sqrt(tx * tx + ty * ty + tz * tz)
    # e_n: bring f_n back into [f_min, f_max] (Alg. 1 lines 5-11)
    if f_n <= f_min:
        s = f_min - f_n
    elif f_n >= f_max:
        s = f_max - f_n
    else:
        s = 0.0
    efx, efy, efz = s * nx, s * ny, s * nz
    # e_t: the tangential excess over the friction cone, opposed (lines 12-16)
    limit = mu_s * f_n if f_n > 0.0 else 0.0
    if f_t > limit and f_t >= TANGENTIAL_EPS:
        k = -(f_t - limit) / f_t  # unit t = tangential / f_t
        efx += k * tx
        efy += k * ty
        efz += k * tz
    m_n = mx * nx + my * ny + mz * nz
    return efx, efy, efz, -mx, -my, -mz, f_n, f_t, m_n


def _ep_kernel(fx, fy, fz, mx, my, mz, nx, ny, nz, f_min, f_max, mu_s, mu_t, k_mb, ginv, verts):
    """Alg. 2 on floats. ``ginv`` is the patch's inverse Gram matrix (9 floats, row-major), ``verts`` its vertices.

    Returns (efx, efy, efz, emx, emy, emz, f_n, f_t, m_n, p_min).
    """
    # Alg. 1's e_f, inline (the controller calls this every cycle): see _sp_kernel
    f_n = fx * nx + fy * ny + fz * nz
    tx, ty, tz = fx - f_n * nx, fy - f_n * ny, fz - f_n * nz
    f_t = math.sqrt(tx * tx + ty * ty + tz * tz)
    if f_n <= f_min:
        s = f_min - f_n
    elif f_n >= f_max:
        s = f_max - f_n
    else:
        s = 0.0
    efx, efy, efz = s * nx, s * ny, s * nz
    limit = mu_s * f_n if f_n > 0.0 else 0.0
    if f_t > limit and f_t >= TANGENTIAL_EPS:
        k = -(f_t - limit) / f_t
        efx += k * tx
        efy += k * ty
        efz += k * tz
    m_n = mx * nx + my * ny + mz * nz
    # pressure law p = p0 + a x + b y from [∫p, ∫p x, ∫p y] = [f_z, -m_y, m_x] (Eqs. 4.5-4.8, corrected)
    r0, r1, r2 = fz, -my, mx
    p0 = ginv[0] * r0 + ginv[1] * r1 + ginv[2] * r2
    a = ginv[3] * r0 + ginv[4] * r1 + ginv[5] * r2
    b = ginv[6] * r0 + ginv[7] * r1 + ginv[8] * r2
    p_min = math.inf
    for vx, vy in verts:
        p = p0 + a * vx + b * vy
        if p < p_min:
            p_min = p
    emx = emy = emz = 0.0
    if p_min <= 0.0:
        # b: unit tangential moment (line 3); e_mb opposes it (line 9)
        bx, by, bz = mx - m_n * nx, my - m_n * ny, mz - m_n * nz
        mt = math.sqrt(bx * bx + by * by + bz * bz)
        if mt >= TANGENTIAL_EPS:
            k = -k_mb * (-p_min) / mt
            emx, emy, emz = k * bx, k * by, k * bz
    # e_mz: torsion beyond μ_t f_n, opposed, either sign (lines 11-15)
    limit = mu_t * f_n if f_n > 0.0 else 0.0
    am = abs(m_n)
    if am > limit:
        k = -(am - limit) * (1.0 if m_n > 0.0 else -1.0)
        emx += k * nx
        emy += k * ny
        emz += k * nz
    return efx, efy, efz, emx, emy, emz, f_n, f_t, m_n, p_min


def patch_kernel_data(patch: Patch) -> tuple[tuple[float, ...], tuple[tuple[float, float], ...]]:
    """The patch's inverse Gram matrix (row-major) and vertices as plain floats, for :func:`_ep_kernel`."""
    ginv = tuple(float(x) for x in np.linalg.inv(patch.gram()).reshape(-1))
    verts = tuple((float(x), float(y)) for x, y in patch.vertices)
    return ginv, verts


# --------------------------------------------------------------------------
# public API


def _split(wrench, normal):
    w = _vec(wrench, 6, "wrench")
    n = unit_normal(normal)
    return w, n


def single_point(wrench, normal, f_min: float, f_max: float, mu_s: float) -> Correction:
    """Algorithm 1 (SP): e_f = e_n + e_t keeps f_min < f_n < f_max and f inside the friction cone (Eq. 4.3); e_m = -m_c.

    ``wrench`` = [fx, fy, fz, mx, my, mz] (N, N·m) applied by the plate to the
    object; ``normal`` the contact normal (normalised here); ``mu_s`` the
    effective coefficient (c_s μ'_s, see :func:`effective_friction`).
    """
    w, n = _split(wrench, normal)
    f_min, f_max = check_force_band(f_min, f_max)
    mu_s = check_friction(mu_s, "mu_s")
    out = _sp_kernel(*w, *n, f_min, f_max, mu_s)
    return Correction(np.array(out[0:3]), np.array(out[3:6]), out[6], out[7], out[8], math.nan)


def extended_patch(
    wrench,
    normal,
    f_min: float,
    f_max: float,
    mu_s: float,
    mu_t: float,
    k_mb: float | None = None,
    patch: Patch | None = None,
    l1: float | None = None,
    l2: float | None = None,
) -> Correction:
    """Algorithm 2 (EP): e_f as in Alg. 1; e_m = e_mb + e_mz from the pressure at the patch's vertices.

    ``e_mb = -k_mb |p_min| b`` when ``p_min ≤ 0`` (Eq. 4.9 violated at a vertex),
    b the unit tangential moment; ``e_mz`` the torsion beyond ``μ_t f_n``.
    μ_t is a length (m). ``k_mb`` (m³) converts a pressure into a moment;
    default: the patch's section modulus (contact.section_modulus), so that
    ``e_mb`` is about the moment excess that tilts the plate off its edge.
    Give the patch as a :class:`Patch` or as the rectangle's sides l1, l2 (m).
    """
    w, n = _split(wrench, normal)
    f_min, f_max = check_force_band(f_min, f_max)
    mu_s = check_friction(mu_s, "mu_s")
    mu_t = check_friction(mu_t, "mu_t")
    if patch is None:
        if l1 is None or l2 is None:
            raise SoftlabError("the EP method needs the patch (or its sides l1, l2 in m)")
        patch = rectangle_patch(l1, l2)
    if k_mb is None:
        k_mb = section_modulus(patch)
    k_mb = float(k_mb)
    if not (math.isfinite(k_mb) and k_mb > 0):
        raise SoftlabError(f"k_mb must be positive (m^3), got {k_mb:g}")
    ginv, verts = patch_kernel_data(patch)
    out = _ep_kernel(*w, *n, f_min, f_max, mu_s, mu_t, k_mb, ginv, verts)
    return Correction(np.array(out[0:3]), np.array(out[3:6]), out[6], out[7], out[8], out[9])


def reference_twist(e_c, k_f, k_m) -> np.ndarray:
    """ξ_d = K_c e_c with K_c = diag[K_f, K_m] (§4.3): [v_d (m/s), ω_d (rad/s)].

    ``k_f`` (m/(s·N)) and ``k_m`` (rad/(s·N·m)) are scalars or 3-vectors (the
    diagonals of K_f and K_m).
    """
    e = _vec(e_c, 6, "e_c")
    kf = np.broadcast_to(np.asarray(k_f, dtype=float), (3,))
    km = np.broadcast_to(np.asarray(k_m, dtype=float), (3,))
    return np.concatenate([kf * e[:3], km * e[3:]])

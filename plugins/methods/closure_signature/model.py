"""The Closure Signature of a closing motion (thesis §1.1, Eqs. 1.1–1.3), as pure functions.

Input: the trajectories of ``n_ref`` reference points, an array of shape
``(n_frames, n_ref, 3)`` in metres, in one frame (the hand's wrist frame in
the thesis). Output: a :class:`ClosureSignature` with the affine transform T
of Eq. 1.2, its polar decomposition A = R U, the eigen-decomposition of U,
``v_cs`` (eigenvector of the smallest eigenvalue) and ``o_h`` (centroid of
all samples).

What is fitted (derived from Eqs. 1.1 and 1.3, see docs/ch1_closure_signature.md):
only the *initial* and *final* positions of the points enter the fit,
``r_j,fin = T r_j,in``; the intermediate frames contribute to ``o_h`` only.
Eq. 1.3 stacks ``M_j = I_3 ⊗ [r_j,in^T 1]``, so ``rank(M) = 3 rank(P)`` with
``P`` the ``n_ref × 4`` matrix of homogeneous initial points: the full fit
has a unique least-squares solution iff the initial points span 3-D space
(``n_ref ≥ 4``, not coplanar). Then ``M t = r_fin`` is the same problem as
``P X = F`` with ``X = [A b]^T``, which is solved here (Eq. 1.3 itself is
kept in :func:`fit_affine_eq13` as the reference implementation).

The planar fallback ("only 6 elements of T are independent", §1.1) is a
2-D affine transform in the plane of the initial points (least-squares plane,
or a plane normal the caller gives): 4 linear + 2 translation unknowns, and
the identity along the normal, whose scaling is not observed. ``v_cs`` is
then the in-plane eigenvector of the smallest in-plane eigenvalue.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from softlab.lazyimport import module
from softlab.errors import SoftlabError

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

#: initial points whose smallest spread is below this fraction of the largest count as coplanar
COPLANAR_RTOL = 1e-3


@dataclass(frozen=True)
class ClosureSignature:
    """The CS of one closing motion. Vectors in the input frame; lengths in metres."""

    v_cs: np.ndarray  # unit vector, largest-magnitude component positive (facts: thesis convention)
    o_h: np.ndarray  # centroid of all samples of all points (m)
    eigenvalues: np.ndarray  # of U, ascending
    eigenvectors: np.ndarray  # columns, matching eigenvalues
    T: np.ndarray  # 4x4 homogeneous affine transform, Eq. 1.2
    R: np.ndarray  # rotation of the polar decomposition A = R U
    U: np.ndarray  # symmetric positive semidefinite stretch
    residual_rms: float  # RMS distance between T r_in and r_fin over the points (m)
    planar: bool = False
    plane_normal: np.ndarray | None = None
    n_points: int = 0
    n_frames: int = 0
    window: tuple[int, int] = (0, 0)  # frame indices used as initial and final (inclusive)
    points: tuple[str, ...] = ()
    warnings: tuple[str, ...] = field(default_factory=tuple)

    @property
    def A(self) -> np.ndarray:
        return self.T[:3, :3]

    @property
    def b(self) -> np.ndarray:
        return self.T[:3, 3]

    def to_dict(self, length_unit: str = "m") -> dict:
        """JSON-able summary; lengths in ``length_unit`` ("m" or "mm")."""
        scale = {"m": 1.0, "mm": 1000.0}[length_unit]
        return {
            "v_cs": [float(x) for x in self.v_cs],
            "o_h": [float(x) * scale for x in self.o_h],
            "eigenvalues": [float(x) for x in self.eigenvalues],
            "eigenvectors": [[float(x) for x in row] for row in self.eigenvectors.T],
            "T": [[float(x) * (scale if j == 3 and i < 3 else 1.0) for j, x in enumerate(row)] for i, row in enumerate(self.T)],
            "R": self.R.tolist(),
            "U": self.U.tolist(),
            "residual_rms": float(self.residual_rms) * scale,
            "planar": bool(self.planar),
            "plane_normal": None if self.plane_normal is None else [float(x) for x in self.plane_normal],
            "n_points": self.n_points,
            "n_frames": self.n_frames,
            "window": list(self.window),
            "points": list(self.points),
            "length_unit": length_unit,
            "warnings": list(self.warnings),
        }


def canonical_sign(v: np.ndarray) -> np.ndarray:
    """``v`` or ``-v``, whichever has its largest-magnitude component positive (works on (..., 3))."""
    v = np.asarray(v, dtype=float)
    idx = np.argmax(np.abs(v), axis=-1)
    comp = np.take_along_axis(v, idx[..., None], axis=-1)
    return np.where(comp < 0, -v, v)


def line_angle(u: np.ndarray, v: np.ndarray) -> float:
    """Angle (rad, in [0, π/2]) between the lines along u and v: a CS direction has no sign.

    Computed as atan2(|u × v|, |u · v|), accurate at every angle: arccos(|u · v|)
    cannot resolve an angle below about 1.5e-8 rad (cos θ ≈ 1 − θ²/2 is 1.0 to
    within one rounding step there), so nearly parallel lines would read 0.
    """
    u = np.asarray(u, float) / np.linalg.norm(u)
    v = np.asarray(v, float) / np.linalg.norm(v)
    return float(np.arctan2(np.linalg.norm(np.cross(u, v)), abs(u @ v)))


def spans_3d(points: np.ndarray, rtol: float = COPLANAR_RTOL) -> bool:
    """True when points (n, 3) are not coplanar (hence rank(M) = 12 in Eq. 1.3)."""
    points = np.asarray(points, float)
    if len(points) < 4:
        return False
    s = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    return bool(s[0] > 0 and s[2] > rtol * s[0])


def fit_affine(r_in: np.ndarray, r_fin: np.ndarray) -> np.ndarray:
    """Least-squares T (4x4) with r_fin ≈ A r_in + b over all points (Eq. 1.3, solved as P X = F)."""
    r_in = np.asarray(r_in, float)
    P = np.hstack([r_in, np.ones((len(r_in), 1))])
    X, *_ = np.linalg.lstsq(P, np.asarray(r_fin, float), rcond=None)
    T = np.eye(4)
    T[:3, :] = X.T
    return T


def fit_affine_eq13(r_in: np.ndarray, r_fin: np.ndarray) -> np.ndarray:
    """Eq. 1.3 literally: build M (3 n_ref × 12) and solve M t = r_fin with the pseudo-inverse.

    Slower than :func:`fit_affine`; kept as the reference the tests and the
    benchmark compare against.
    """
    n = len(r_in)
    M = np.zeros((3 * n, 12))
    for j in range(n):
        h = np.append(np.asarray(r_in[j], float), 1.0)
        for row in range(3):
            M[3 * j + row, 4 * row : 4 * row + 4] = h
    t = np.linalg.pinv(M) @ np.asarray(r_fin, float).reshape(-1)
    T = np.eye(4)
    T[:3, :] = t.reshape(3, 4)
    return T


def _plane_basis(r_in: np.ndarray, normal: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centroid, in-plane basis E (3x2) and unit normal of the plane of the initial points."""
    c = r_in.mean(axis=0)
    if normal is None:
        _, _, vt = np.linalg.svd(r_in - c)
        n = vt[2]
    else:
        n = np.asarray(normal, float)
        n = n / np.linalg.norm(n)
    # a basis of the plane: the largest spread direction projected into the plane first
    _, _, vt = np.linalg.svd(r_in - c)
    e1 = vt[0] - (vt[0] @ n) * n
    if np.linalg.norm(e1) < 1e-9:
        e1 = vt[1] - (vt[1] @ n) * n
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    return c, np.column_stack([e1, e2]), canonical_sign(n)


def fit_planar(r_in: np.ndarray, r_fin: np.ndarray, normal: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The planar transform (6 unknowns): a 2-D affine map in the plane of the initial points.

    Returns (T 4x4, the in-plane linear part A2 (2x2), E (3x2 basis), normal).
    The 3-D T is the identity along the normal: its out-of-plane scaling is
    not observed by coplanar points.
    """
    c, E, n = _plane_basis(r_in, normal)
    p_in = (r_in - c) @ E
    p_fin = (r_fin - c) @ E
    if len(r_in) < 3 or np.linalg.matrix_rank(p_in - p_in.mean(axis=0), tol=1e-9 * max(1.0, np.abs(p_in).max())) < 2:
        raise SoftlabError(
            "the reference points are collinear or fewer than 3: no closure signature can be fitted",
            hint="track at least 3 points that are not on one line (4 not in one plane for the full 3-D fit)",
        )
    P = np.hstack([p_in, np.ones((len(p_in), 1))])
    X, *_ = np.linalg.lstsq(P, p_fin, rcond=None)
    A2, b2 = X[:2].T, X[2]
    A3 = E @ A2 @ E.T + np.outer(n, n)
    b3 = c + E @ b2 - A3 @ c
    T = np.eye(4)
    T[:3, :3] = A3
    T[:3, 3] = b3
    return T, A2, E, n


def polar(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Right polar decomposition A = R U (scipy.linalg.polar), U symmetrised against round-off."""
    from scipy.linalg import polar as _polar

    R, U = _polar(A, side="right")
    return R, 0.5 * (U + U.T)


def closure_signature(
    trajectories: np.ndarray,
    *,
    window: tuple[int, int] | None = None,
    planar: bool | None = None,
    normal: np.ndarray | None = None,
    points: tuple[str, ...] | list[str] = (),
    rtol: float = COPLANAR_RTOL,
) -> ClosureSignature:
    """The CS of a closing motion (thesis §1.1 "Definition: Closure Signature").

    ``trajectories``: (n_frames, n_ref, 3) in metres. ``window``: (first,
    last) frame indices, inclusive — a sub-motion such as pre-shape → closed
    (§1.1.2); the whole recording by default. ``planar``: None chooses the
    planar fallback only when the initial points do not span 3-D space;
    True forces it (in the plane of ``normal`` if given). Frames and points
    must be free of NaN (readers interpolate short gaps first).
    """
    traj = np.asarray(trajectories, dtype=float)
    if traj.ndim != 3 or traj.shape[2] != 3:
        raise SoftlabError(f"trajectories must have shape (frames, points, 3), got {traj.shape}")
    n_frames, n_ref, _ = traj.shape
    if n_frames < 2:
        raise SoftlabError(f"a closing motion needs at least 2 frames, got {n_frames}")
    first, last = (0, n_frames - 1) if window is None else (int(window[0]), int(window[1]))
    if first < 0:
        first += n_frames
    if last < 0:
        last += n_frames
    if not (0 <= first < last < n_frames):
        raise SoftlabError(
            f"frame window {window} is not inside the {n_frames} frames with first < last",
            hint=f"use indices between 0 and {n_frames - 1}",
        )
    seg = traj[first : last + 1]
    bad = np.argwhere(~np.isfinite(seg).all(axis=2))
    if len(bad):
        f, j = bad[0]
        name = points[j] if j < len(points) else f"#{j}"
        raise SoftlabError(
            f"{len(bad)} missing samples (NaN) in the window, first at frame index {first + f}, point {name}",
            hint="fill the gaps (the readers interpolate short gaps) or choose another --frames window",
        )
    r_in, r_fin = seg[0], seg[-1]
    warnings: list[str] = []
    full = spans_3d(r_in, rtol)
    use_planar = (not full) if planar is None else bool(planar)
    if planar is False and not full:
        raise SoftlabError(
            f"the {n_ref} initial points do not span 3-D space (fewer than 4 or coplanar): rank(M) < 12",
            hint="allow the planar fallback (leave out --no-planar) or track a point off the plane",
        )
    if use_planar:
        T, A2, E, n = fit_planar(r_in, r_fin, normal)
        if planar is None:
            warnings.append(
                f"{n_ref} initial points do not span 3-D space: planar transform fitted (6 unknowns)"
            )
        R2, U2 = polar(A2)
        w2, V2 = np.linalg.eigh(U2)
        vecs_in_plane = E @ V2  # 3x2
        lam = np.array([w2[0], w2[1], 1.0])
        vecs = np.column_stack([vecs_in_plane, n])
        order = np.argsort(lam, kind="stable")
        R = E @ R2 @ E.T + np.outer(n, n)
        U = E @ U2 @ E.T + np.outer(n, n)
        v = vecs_in_plane[:, 0]
        eigenvalues, eigenvectors = lam[order], vecs[:, order]
        plane_normal = n
    else:
        T = fit_affine(r_in, r_fin)
        R, U = polar(T[:3, :3])
        eigenvalues, eigenvectors = np.linalg.eigh(U)
        v = eigenvectors[:, 0]
        plane_normal = None
    if np.linalg.det(T[:3, :3]) < 0:
        warnings.append("the fitted linear map reflects space (det A < 0): R is not a rotation")
    pred = r_in @ T[:3, :3].T + T[:3, 3]
    residual = float(np.sqrt(np.mean(np.sum((pred - r_fin) ** 2, axis=1))))
    eigenvectors = canonical_sign(eigenvectors.T).T
    return ClosureSignature(
        v_cs=canonical_sign(v / np.linalg.norm(v)),
        o_h=seg.reshape(-1, 3).mean(axis=0),
        eigenvalues=eigenvalues,
        eigenvectors=eigenvectors,
        T=T,
        R=R,
        U=U,
        residual_rms=residual,
        planar=use_planar,
        plane_normal=plane_normal,
        n_points=n_ref,
        n_frames=last - first + 1,
        window=(first, last),
        points=tuple(points),
        warnings=tuple(warnings),
    )


def transform_frame(cs: ClosureSignature, H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(v_cs, o_h) expressed in another frame: H (4x4) maps the CS's frame into it."""
    H = np.asarray(H, float)
    return canonical_sign(H[:3, :3] @ cs.v_cs), H[:3, :3] @ cs.o_h + H[:3, 3]


def cs_evolution(trajectories: np.ndarray) -> dict[str, np.ndarray]:
    """The CS from the first frame to every later frame k, vectorised over k (full 3-D fit only).

    Shows how the CS direction settles during a closure. Returns arrays
    ``v_cs`` (n_frames-1, 3), ``eigenvalues`` (n_frames-1, 3) and
    ``o_h`` (n_frames-1, 3), row k-1 for the window (0, k). The initial points
    are the same for every window, so one pseudo-inverse of P serves all
    fits, and the polar decomposition comes from one batched SVD
    (A = W S Vᵀ ⇒ U = V S Vᵀ).
    """
    traj = np.asarray(trajectories, float)
    n_frames, n_ref, _ = traj.shape
    r_in = traj[0]
    if not spans_3d(r_in):
        raise SoftlabError("cs_evolution needs initial points that span 3-D space")
    P = np.hstack([r_in, np.ones((n_ref, 1))])
    X = np.einsum("ij,kjc->kic", np.linalg.pinv(P), traj[1:])  # (k, 4, 3)
    A = np.transpose(X[:, :3, :], (0, 2, 1))
    _, S, Vt = np.linalg.svd(A)
    U = np.einsum("kji,kj,kjl->kil", Vt, S, Vt)
    w, V = np.linalg.eigh(U)
    csum = np.cumsum(traj.sum(axis=1), axis=0)  # running sum over frames of per-frame point sums
    counts = (np.arange(1, n_frames) + 1) * n_ref
    return {
        "v_cs": canonical_sign(V[:, :, 0]),
        "eigenvalues": w,
        "o_h": csum[1:] / counts[:, None],
    }

"""The §3.3 measures of a Mag-Gripper grasp, computed from the cloth's vertices and the face's contacts.

Pure functions of arrays (metres), so that each has a test on a constructed
vertex set with a known answer (tests/ch3/test_measures.py). The cloth is a
triangle mesh: ``vertices`` (N x 3, now), ``rest`` (N x 3, the garment laid
flat: its material coordinates) and ``faces`` (F x 3 vertex indices).

§3.3.3 (with and without the electromagnet; the thesis painted the jaw tips):

- **jaw mark**: the material point of the fabric that a jaw tip first
  touches while the jaws close. It is the point of the cloth's surface
  directly below the middle of the tip's inner bottom edge, at the first
  instant that edge comes within the fabric's half thickness (+ ``tol``) of
  the surface, mapped to rest coordinates through its triangle's barycentric
  coordinates (``surface_below``, ``material_point``). The grooved tip then
  holds that point ("the contact points between cloth and jaws do not
  change", §3.4.3).
- **distance between the jaw marks** (``jaw_mark_distance``): the distance
  between the two marks in rest coordinates, the garment laid flat, as the
  thesis measured the painted marks' centres (~5 cm with the magnet, ~10 cm
  without).
- **fabric caught between the jaws** (``fabric_caught``): the area of fabric,
  in rest coordinates, that the closed jaws trap: the strip between the two
  marks, as wide as the tips (their extent along y), clipped to the garment.
- **wrinkle measure** (``wrinkle``): the cloth's mean bending, the
  edge-length weighted mean of the absolute dihedral angle between the two
  triangles at every interior edge, in degrees: 0 for a flat cloth; a single
  fold of angle α along edges of total rest length L gives α L / (the
  interior edges' total rest length).

§3.3.1 (Table 3.1; the thesis painted the face and measured the marks on the plate):

- **mark spread** (``mark_spread``): the diameter (largest distance between
  two points) of the union, over the trials, of the face's print on the
  plate: the disc of the face's radius about the face's centre at the
  contact, intersected with the plate's square, in the plate's frame. The
  thesis measured "the distance between the two furthest points" of the ten
  marks and calls it a radius.
"""

from __future__ import annotations

import numpy as np


def surface_below(vertices: np.ndarray, faces: np.ndarray, xy) -> tuple[float, int, np.ndarray] | None:
    """The highest point of the mesh's surface over ``xy``: (z, triangle index, barycentric coordinates), or None."""
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=int)
    p = np.asarray(xy, dtype=float)[:2]
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    e1, e2, r = (b - a)[:, :2], (c - a)[:, :2], p - a[:, :2]
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    ok = np.abs(det) > 1e-15  # triangles seen edge-on from above cover no area
    safe = np.where(ok, det, 1.0)
    u = (r[:, 0] * e2[:, 1] - r[:, 1] * e2[:, 0]) / safe
    w = (e1[:, 0] * r[:, 1] - e1[:, 1] * r[:, 0]) / safe
    inside = ok & (u >= -1e-12) & (w >= -1e-12) & (u + w <= 1 + 1e-12)
    if not inside.any():
        return None
    z = a[:, 2] + u * (b - a)[:, 2] + w * (c - a)[:, 2]
    k = int(np.flatnonzero(inside)[np.argmax(z[inside])])
    return float(z[k]), k, np.array([1.0 - u[k] - w[k], u[k], w[k]])


def material_point(rest: np.ndarray, faces: np.ndarray, k: int, bary: np.ndarray) -> np.ndarray:
    """The rest (material) coordinates of the point with barycentric ``bary`` in triangle ``k``."""
    return np.asarray(bary, dtype=float) @ np.asarray(rest, dtype=float)[np.asarray(faces)[k]]


def touch_mark(vertices, faces, rest, edge_point, half_thickness: float, tol: float = 0.001):
    """The mark a tip leaves if its inner bottom edge's middle ``edge_point`` (x, y, z) touches the cloth now.

    Touching: the point is within ``half_thickness + tol`` of the surface below it (or under it). Returns the
    mark's rest coordinates, or None (not touching, or no cloth below).
    """
    q = surface_below(vertices, faces, edge_point[:2])
    if q is None:
        return None
    z, k, bary = q
    if float(edge_point[2]) > z + half_thickness + tol:
        return None
    return material_point(rest, faces, k, bary)


def jaw_mark_distance(mark_l, mark_r) -> float:
    """Distance (m) between the two jaw marks, the garment laid flat."""
    return float(np.linalg.norm(np.asarray(mark_l, dtype=float)[:2] - np.asarray(mark_r, dtype=float)[:2]))


def fabric_caught(mark_l, mark_r, width: float, rest: np.ndarray, samples: int = 200) -> float:
    """Area (m²) of the strip between the marks, ``width`` wide, inside the garment's rest outline (its bounding box).

    The strip is sampled on a ``samples`` x ``samples / 4`` grid of cell centres (the garment here is a
    rectangle in rest coordinates, so the clip is to its bounding box).
    """
    a, b = np.asarray(mark_l, dtype=float)[:2], np.asarray(mark_r, dtype=float)[:2]
    length = float(np.linalg.norm(b - a))
    if length == 0.0 or width <= 0.0:
        return 0.0
    t = (b - a) / length
    nrm = np.array([-t[1], t[0]])
    r = np.asarray(rest, dtype=float)[:, :2]
    lo, hi = r.min(axis=0), r.max(axis=0)
    ns, nw = samples, max(samples // 4, 1)
    s = (np.arange(ns) + 0.5) / ns * length
    w = ((np.arange(nw) + 0.5) / nw - 0.5) * width
    pts = a + s[:, None, None] * t + w[None, :, None] * nrm
    inside = np.all((pts >= lo - 1e-12) & (pts <= hi + 1e-12), axis=-1)
    return float(inside.mean() * length * width)


def wrinkle(vertices: np.ndarray, faces: np.ndarray, rest: np.ndarray) -> float:
    """Edge-length weighted mean |dihedral angle| (degrees) over the interior edges; 0 with none."""
    v = np.asarray(vertices, dtype=float)
    r = np.asarray(rest, dtype=float)
    f = np.asarray(faces, dtype=int)
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    edges: dict[tuple[int, int], list[int]] = {}
    for k, tri in enumerate(f):
        for i in range(3):
            e = tuple(sorted((int(tri[i]), int(tri[(i + 1) % 3]))))
            edges.setdefault(e, []).append(k)
    num = den = 0.0
    for (i, j), tris in edges.items():
        if len(tris) != 2:
            continue  # a border edge
        c = float(np.clip(np.dot(n[tris[0]], n[tris[1]]), -1.0, 1.0))
        length = float(np.linalg.norm(r[i] - r[j]))
        num += np.degrees(np.arccos(c)) * length
        den += length
    return num / den if den > 0 else 0.0


def mark_spread(centres, face_radius: float, side: float, n: int = 720) -> float:
    """Diameter (m) of the union of the discs (``face_radius`` about each centre) cut to the plate's square.

    ``centres``: the face's centre at each contact (x, y in the plate's frame, m); the square has side
    ``side`` about the origin. The boundary of each disc ∩ square is sampled (``n`` points on the circle,
    ``n`` on the square's edges, its corners), the points inside both kept, and the largest distance
    between two of them over their convex hull is the diameter. Empty (no overlap at all): 0.
    """
    h = side / 2
    ang = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([np.cos(ang), np.sin(ang)], axis=1) * face_radius
    tt = np.linspace(-h, h, n)
    edge = np.concatenate([np.stack([tt, np.full(n, s * h)], 1) for s in (-1, 1)]
                          + [np.stack([np.full(n, s * h), tt], 1) for s in (-1, 1)])
    pts = []
    for c in np.asarray(centres, dtype=float).reshape(-1, 2):
        cand = np.concatenate([c + ring, edge])
        keep = (np.all(np.abs(cand) <= h + 1e-12, axis=1)
                & (np.linalg.norm(cand - c, axis=1) <= face_radius + 1e-12))
        pts.append(cand[keep])
    p = np.concatenate(pts) if pts else np.zeros((0, 2))
    if len(p) < 2:
        return 0.0
    try:
        from scipy.spatial import ConvexHull

        p = p[ConvexHull(p).vertices]
    except Exception:  # degenerate (collinear) point sets: all of them
        pass
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=-1)
    return float(d.max())

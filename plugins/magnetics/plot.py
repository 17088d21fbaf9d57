"""The funnel figure of ``softlab magnet funnel --plot`` (thesis Fig. 2.1).

matplotlib (Agg backend) is imported inside :func:`plot_funnel` only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from softlab_plugins.magnetics import physics as ph


def _plane(path: np.ndarray, fixed_at: np.ndarray) -> tuple[int, int]:
    """The two coordinate axes along which the path and the fixed magnet spread most (a side view)."""
    pts = np.vstack([path, fixed_at])
    spread = pts.max(axis=0) - pts.min(axis=0)
    i, j = sorted(np.argsort(spread)[-2:])
    return int(i), int(j)


def plot_funnel(path, m_moving, m_fixed, step, fixed_at, contact, out: Path, panels: int = 3) -> Path:
    """Fig. 2.1: the neighbourhoods of the first ``panels`` steps, coloured by energy (the lower, the larger
    the dot), the chosen neighbour (star), the fixed magnet (purple star), and the whole path beside them."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    path = np.asarray(path, dtype=float)
    fixed_at = np.asarray(fixed_at, dtype=float)
    i, j = _plane(path, fixed_at)
    names = "xyz"
    n = min(panels, max(1, len(path) - 1))
    fig, axes = plt.subplots(1, n + 1, figsize=(3.6 * (n + 1), 3.6), squeeze=False)
    for k in range(n):
        ax = axes[0, k]
        s = ph.funnel_step(path[k], m_moving, m_fixed, step, fixed_at, contact)
        ok = np.isfinite(s.energy)
        u = s.energy[ok]
        span = float(u.max() - u.min()) or 1.0
        size = 20 + 180 * (u.max() - u) / span  # the smaller the energy, the larger the dot (as in Fig. 2.1)
        sc = ax.scatter(s.candidates[ok, i] * 1e3, s.candidates[ok, j] * 1e3, c=u, s=size, cmap="inferno", alpha=0.8)
        ax.scatter(*(path[k, [i, j]] * 1e3), marker="o", s=60, facecolors="none", edgecolors="red", label="p_t")
        ax.scatter(*(s.next[[i, j]] * 1e3), marker="*", s=160, color="red", label="p_t+1")
        ax.set_title(f"({'abc'[k] if k < 3 else k}) step {k}")
        ax.set_xlabel(f"{names[i]} (mm)")
        ax.set_ylabel(f"{names[j]} (mm)")
        ax.set_aspect("equal", adjustable="datalim")
        fig.colorbar(sc, ax=ax, label="U (J)", shrink=0.8)
    ax = axes[0, n]
    ax.plot(path[:, i] * 1e3, path[:, j] * 1e3, "-o", ms=2, color="red", label="path")
    ax.scatter(*(fixed_at[[i, j]] * 1e3), marker="*", s=200, color="purple", label="fixed magnet")
    ax.set_title(f"path: {len(path) - 1} steps")
    ax.set_xlabel(f"{names[i]} (mm)")
    ax.set_ylabel(f"{names[j]} (mm)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7)
    fig.suptitle("Magnetic funnels (Eq. 2.1): each step goes to the neighbour of least energy")
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out

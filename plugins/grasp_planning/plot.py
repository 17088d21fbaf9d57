"""A Fig. 1.7 / 1.11-style overlay of a planned grasp on its depth image.

Drawn: the depth image; every scored candidate as a short jaw line coloured by its quality (Fig. 1.7's
first panel); the chosen grasp's jaw opening (white) with its two contacts; and, when a hand was aligned,
its CS axis v_CS through o_h projected into the image (Fig. 1.11). matplotlib (Agg) is imported inside
:func:`plot_plan` only.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def _to_pixels(K, pose, p_world) -> np.ndarray:
    p = (np.atleast_2d(np.asarray(p_world, float)) - pose[:3, 3]) @ pose[:3, :3]
    return K.project(p)


def plot_plan(depth, K, pose, result, out, *, hand: dict | None = None, title: str = "") -> Path:
    """Write the overlay PNG for a :class:`.planner.PlanResult` (``hand``: the command's hand report)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    d = np.asarray(depth, float)
    shown = np.where(d > 0, d, np.nan)
    fig, ax = plt.subplots(figsize=(7.5, 6))
    im = ax.imshow(shown, cmap="gray_r", interpolation="nearest")
    fig.colorbar(im, ax=ax, fraction=0.04, label="depth (m)")
    ev = np.asarray(result.evaluated)
    g = result.grasp
    half = 4.0
    if g is not None:
        half = 0.5 * g.grasp.width * 0.5 * (K.fx + K.fy) / max(g.grasp.depth, 1e-3)
    if len(ev):
        ca, sa = np.cos(ev[:, 2]), np.sin(ev[:, 2])
        r = 0.35 * half
        segs = np.stack([np.stack([ev[:, 0] - r * ca, ev[:, 1] - r * sa], -1),
                         np.stack([ev[:, 0] + r * ca, ev[:, 1] + r * sa], -1)], axis=1)
        lc = LineCollection(segs, cmap="jet", linewidths=1.0, alpha=0.8)
        lc.set_array(ev[:, 3])
        lc.set_clim(0.0, 1.0)
        ax.add_collection(lc)
        fig.colorbar(lc, ax=ax, fraction=0.04, label="candidate quality")
    if g is not None:
        u, v, a = g.grasp.u, g.grasp.v, g.grasp.angle
        ax.plot([u - half * math.cos(a), u + half * math.cos(a)], [v - half * math.sin(a), v + half * math.sin(a)],
                color="w", lw=3, solid_capstyle="butt", label=f"grasp (q = {g.quality:.2f})")
        c = np.asarray(g.info.get("contacts_px", []), float).reshape(-1, 2)
        if len(c):
            ax.plot(c[:, 0], c[:, 1], "o", mfc="none", mec="m", ms=8, mew=2, label="contacts")
        ax.plot(u, v, "w+", ms=10, mew=2)
        if hand is not None:
            o = np.asarray(hand["o_h_world"], float)
            vcs = np.asarray(hand["v_cs_world"], float)
            L = 0.6 * g.grasp.width
            ends = _to_pixels(K, pose, [o - L * vcs, o + L * vcs])
            name = "CS" if hand["alignment"]["method"] == "cs" else "S"
            ax.plot(ends[:, 0], ends[:, 1], color="c", lw=2, ls="--",
                    label=f"v_CS after {name}-alignment ({hand['closure']})")
        ax.legend(loc="upper right", fontsize=8, framealpha=0.8)
    else:
        ax.set_title(f"no grasp: {result.reason}", fontsize=9)
    ax.set_xlim(-0.5, d.shape[1] - 0.5)
    ax.set_ylim(d.shape[0] - 0.5, -0.5)
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out

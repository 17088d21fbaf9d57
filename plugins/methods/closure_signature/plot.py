"""The thesis's Fig. 1.3 / 1.5: initial and final reference points and the CS arrow at o_h.

matplotlib (Agg backend) is imported inside :func:`plot_cs` only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .model import ClosureSignature


def plot_cs(trajectories: np.ndarray, cs: ClosureSignature, out: str | Path, title: str = "",
            points: list[str] | None = None) -> Path:
    """Write a PNG with a top view (x–y, as the thesis's figures) and a side view (x–z); mm."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    traj = np.asarray(trajectories, float) * 1000.0
    first, last = cs.window
    r_in, r_fin = traj[first], traj[last]
    o = cs.o_h * 1000.0
    span = np.ptp(traj[first : last + 1].reshape(-1, 3), axis=0).max()
    arrow = cs.v_cs * max(span, 1e-6) * 0.4
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.8))
    for ax, (i, j, name) in zip(axes, ((0, 1, "top view"), (0, 2, "side view"))):
        ax.plot(traj[first : last + 1, :, i], traj[first : last + 1, :, j], color="0.8", lw=0.8)
        ax.scatter(r_in[:, i], r_in[:, j], facecolors="none", edgecolors="m", s=60, label="initial")
        ax.scatter(r_fin[:, i], r_fin[:, j], marker="*", color="r", s=80, label="final")
        for sgn in (1, -1):  # v_CS is a line: draw both halves
            ax.annotate("", xy=(o[i] + sgn * arrow[i], o[j] + sgn * arrow[j]), xytext=(o[i], o[j]),
                        arrowprops={"arrowstyle": "->", "color": "b", "lw": 2})
        ax.plot(o[i], o[j], "bo", label="o_h")
        if points:
            for k, p in enumerate(points):
                ax.annotate(p, (r_in[k, i], r_in[k, j]), fontsize=7, color="0.3")
        ax.set_xlabel("xyz"[i] + " (mm)")
        ax.set_ylabel("xyz"[j] + " (mm)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(name)
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    v = ", ".join(f"{x:.3f}" for x in cs.v_cs)
    oh = ", ".join(f"{x:.0f}" for x in o)
    fig.suptitle((title + "\n" if title else "") + f"v_CS = [{v}], o_h = [{oh}] mm")
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out

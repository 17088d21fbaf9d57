"""Fig. 5.3 of the thesis: the FingerPen and FreeFinger velocity ellipsoids and their writing-plane ellipses.

matplotlib (Agg) is imported here only, when a figure is asked for. The
ellipsoids are drawn at the index tip over the hand's bone lines, in mm,
with semi-axes in mm/s per rad/s scaled by ``display_scale`` so that they
fit the hand; panel (c) draws the sections (solid) and projections (dashed)
superimposed in the plane's (transverse, longitudinal) coordinates.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from softlab.errors import SoftlabError


def _ellipsoid_mesh(center, semi, V, n=24):
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n), np.linspace(0, np.pi, n // 2))
    pts = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1) * semi
    pts = pts @ V.T + center
    return pts[..., 0], pts[..., 1], pts[..., 2]


def _palm(ax, scale: float):
    from softlab_plugins.hands.human_hand.kinematics import BASE_POSITION

    b = BASE_POSITION
    pts = np.array([b["thumb"], b["index"], b["middle"], b["ring"], b["little"], [0.024, 0, 0], [-0.024, 0, 0], b["thumb"]])
    pts = pts * 1e3 * scale
    ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-", color="0.6", lw=1)


def _bones(ax, frames: dict, color="0.3"):
    for f, fr in frames.items():
        o = fr[..., :3, 3] * 1e3
        ax.plot(o[:, 0], o[:, 1], o[:, 2], "-o", color=color, ms=2, lw=1.5)


def manipulability_figure(reports: dict[str, dict], out: str | Path, display_scale: float = 0.5) -> Path:
    """Write Fig. 5.3 (a: FingerPen, b: FreeFinger, c: writing-plane ellipses) to ``out`` (PNG/PDF/SVG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from softlab_plugins.hands.human_hand import kinematics, posture as pst

    out = Path(out)
    if not out.parent.exists():
        raise SoftlabError(f"cannot write {out}: folder {out.parent} does not exist")
    fig = plt.figure(figsize=(13, 4.5))
    colors = {"fingerpen": "#e0a800", "freefinger": "#1f5fbf"}
    titles = {"fingerpen": "(a) FingerPen", "freefinger": "(b) FreeFinger"}
    for k, name in enumerate(("fingerpen", "freefinger")):
        ax = fig.add_subplot(1, 3, k + 1, projection="3d")
        rep = reports.get(name)
        if rep is None:
            ax.set_axis_off()
            continue
        q = np.asarray(rep["q_rad"])
        scale = rep.get("scale", 1.0)
        if name == "fingerpen":
            frames = pst.fingerpen_frames(q, scale)
            tip = frames["index"][4, :3, 3]
        else:
            frames = {"index": kinematics.finger_frames("index", q, scale)}
            tip = frames["index"][4, :3, 3]
        _palm(ax, scale)
        _bones(ax, frames)
        semi = np.asarray(rep["ellipsoid"]["semi_axes"]) * 1e3 * display_scale
        V = np.asarray(rep["ellipsoid"]["directions"]).T
        X, Y, Z = _ellipsoid_mesh(tip * 1e3, semi, V)
        ax.plot_surface(X, Y, Z, color=colors[name], alpha=0.35, linewidth=0)
        ax.set_title(titles[name])
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_zlabel("z (mm)")
        ax.set_box_aspect((1, 1, 1))
        lim = np.array([ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d()])
        mid, half = lim.mean(axis=1), (lim[:, 1] - lim[:, 0]).max() / 2
        ax.set_xlim3d(mid[0] - half, mid[0] + half)
        ax.set_ylim3d(mid[1] - half, mid[1] + half)
        ax.set_zlim3d(mid[2] - half, mid[2] + half)
    ax = fig.add_subplot(1, 3, 3)
    t = np.linspace(0, 2 * np.pi, 200)
    for name, rep in reports.items():
        for kind, style in (("section", "-"), ("projection", "--")):
            e = rep.get(kind)
            if not e:
                continue
            a, b = np.asarray(e["semi_axes"]) * 1e3
            D = np.asarray(e["directions_plane"]).T
            pts = D @ np.stack([a * np.cos(t), b * np.sin(t)])
            ax.plot(pts[0], pts[1], style, color=colors[name], label=f"{name} {kind}")
    ax.set_aspect("equal")
    ax.axhline(0, color="0.8", lw=0.5)
    ax.axvline(0, color="0.8", lw=0.5)
    ax.set_xlabel("transverse (mm/s per rad/s)")
    ax.set_ylabel("longitudinal (mm/s per rad/s)")
    ax.set_title("(c) writing plane")
    ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(f"Velocity ellipsoids (semi-axes × {display_scale:g} in panels a, b)")
    fig.tight_layout()
    try:
        fig.savefig(out, dpi=120)
    except (OSError, ValueError) as exc:
        raise SoftlabError(f"cannot write {out}: {exc}") from None
    finally:
        plt.close(fig)
    return out

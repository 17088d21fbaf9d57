"""Human hand model: FingerPen/FreeFinger manipulability, the solved FingerPen posture, sensitivity batches.

Heavy work (numpy, scipy, matplotlib) is imported inside the commands.
Angles on flags are radians for joint vectors (``--q``) and degrees where
the flag name says ``-deg``; outputs are SI in ``--json`` and mm/s per
rad/s in the text summary.
"""

from __future__ import annotations

from enum import Enum

import typer

from softlab.errors import SoftlabError

app = typer.Typer(help=__doc__.split("\n")[0], no_args_is_help=True, add_completion=False, rich_markup_mode=None)


class Posture(str, Enum):
    fingerpen = "fingerpen"
    freefinger = "freefinger"


class Model(str, Enum):
    thesis = "thesis"
    twist = "twist"
    rigid = "rigid"


def _parse_q(text: str | None, expected: int, what: str):
    if text is None:
        return None
    import numpy as np

    parts = [p for p in text.replace(",", " ").split() if p]
    try:
        q = np.array([float(p) for p in parts])
    except ValueError:
        raise SoftlabError(f"--q must be numbers (rad), got '{text}'", hint=f"e.g. --q {','.join(['0.5'] * expected)}") from None
    if q.size != expected:
        raise SoftlabError(f"--q needs {expected} joint angles for {what}, got {q.size}", hint="angles in rad, comma-separated")
    if not np.all(np.isfinite(q)) or np.any(np.abs(q) > 2 * np.pi):
        raise SoftlabError("--q angles must be finite and within ±2π rad")
    return q


def _check_scale(scale: float) -> None:
    if not (0.3 <= scale <= 3.0):
        raise SoftlabError(f"--scale {scale} is outside 0.3..3", hint="1.0 is the paradigmatic hand")


def _print_ellipse(label: str, e: dict | None) -> None:
    if not e:
        typer.echo(f"  {label}: degenerate (flat ellipsoid)")
        return
    a, b = (1e3 * x for x in e["semi_axes"])
    typer.echo(
        f"  {label}: semi-axes {a:.3f}, {b:.3f} mm/s; major axis at {e['major_angle_deg']:.1f}° from transverse; "
        f"rays transverse {1e3 * e['ray_transverse']:.3f}, longitudinal {1e3 * e['ray_longitudinal']:.3f} mm/s"
    )


@app.command()
def manipulability(
    posture: Posture = typer.Option(Posture.fingerpen, "--posture", help="fingerpen (Eq. 5.1) or freefinger (Eq. 5.2)."),
    q: str = typer.Option(None, "--q", help="Joint angles (rad), comma-separated: 4 (index) for freefinger, 12 (thumb, index, middle) for fingerpen; default: the solved/reference posture."),
    scale: float = typer.Option(1.0, "--scale", help="Hand size factor (1 = paradigmatic hand)."),
    plane_tilt_deg: float = typer.Option(0.0, "--plane-tilt-deg", help="Writing-plane tilt about the hand's transverse axis (deg); 0 = parallel to the palm."),
    model: Model = typer.Option(Model.thesis, "--model", help="FingerPen model: thesis (Eq. 5.1, 3×12 G), twist (6×12 G) or rigid (compatible q̇ only)."),
    char_length_mm: float = typer.Option(None, "--char-length-mm", help="twist model only: the characteristic length (mm) that weighs its rotation rows against its velocity rows; default: the index distal phalanx (15 mm × scale)."),
    json_out: bool = typer.Option(False, "--json", help="Print the full report as JSON (SI units)."),
    plot: str = typer.Option(None, "--plot", help="Write Fig. 5.3 (both postures) to this PNG/PDF/SVG file."),
) -> None:
    """Velocity ellipsoid (semi-axes, directions) and its writing-plane section and projection (thesis §5.3)."""
    import math

    from softlab_plugins.hands.human_hand import manipulability as m

    _check_scale(scale)
    if not math.isfinite(plane_tilt_deg) or abs(plane_tilt_deg) > 90:
        raise SoftlabError(f"--plane-tilt-deg {plane_tilt_deg} is outside ±90")
    tilt = math.radians(plane_tilt_deg)
    qv = _parse_q(q, 4 if posture is Posture.freefinger else 12, posture.value)
    char_length = None
    if char_length_mm is not None:
        if not (math.isfinite(char_length_mm) and 0.1 <= char_length_mm <= 1000.0):
            raise SoftlabError(f"--char-length-mm {char_length_mm} is outside 0.1..1000", hint="15 (the index distal phalanx) is the default")
        char_length = char_length_mm * 1e-3
    rep = m.analyze(posture.value, qv, scale, tilt, model.value, char_length)
    if posture is Posture.fingerpen and qv is None:
        from softlab_plugins.hands.human_hand.posture import fingerpen_posture

        rep["posture_search"] = fingerpen_posture(scale, tilt).to_dict()
    if plot:
        from softlab_plugins.hands.human_hand.plot import manipulability_figure

        other = "freefinger" if posture is Posture.fingerpen else "fingerpen"
        reports = {posture.value: rep, other: m.analyze(other, None, scale, tilt)}
        rep["plot"] = str(manipulability_figure(reports, plot))
    if json_out:
        import json

        typer.echo(json.dumps(rep, indent=2))
        return
    typer.echo(f"{posture.value} ({rep['model']}), q = [{', '.join(f'{x:.4f}' for x in rep['q_rad'])}] rad")
    if "characteristic_length_m" in rep:
        typer.echo(f"  characteristic length L = {1e3 * rep['characteristic_length_m']:.3f} mm (weighs the rotation rows)")
    semi = ", ".join(f"{1e3 * x:.3f}" for x in rep["ellipsoid"]["semi_axes"])
    typer.echo(f"  ellipsoid semi-axes: {semi} mm/s per rad/s")
    for s, d in zip(rep["ellipsoid"]["semi_axes"], rep["ellipsoid"]["directions"]):
        typer.echo(f"    {1e3 * s:8.3f} along [{', '.join(f'{x:+.4f}' for x in d)}]")
    _print_ellipse("section (on the plane)", rep["section"])
    _print_ellipse("projection", rep["projection"])
    search = rep.get("posture_search")
    if search and not search["success"]:
        typer.echo(f"  warning: the posture search left a contact error of {1e3 * search['contact_error_m']:.2f} mm", err=True)
    if plot:
        typer.echo(f"  figure: {rep['plot']}")


@app.command("posture")
def posture_cmd(
    scale: float = typer.Option(1.0, "--scale", help="Hand size factor (1 = paradigmatic hand)."),
    plane_tilt_deg: float = typer.Option(0.0, "--plane-tilt-deg", help="Writing-plane tilt (deg)."),
    json_out: bool = typer.Option(False, "--json", help="Print as JSON."),
) -> None:
    """Solve the FingerPen posture from its contact constraints (least squares, joint limits, comfort)."""
    import math

    from softlab_plugins.hands.human_hand.posture import FP_FINGERS, fingerpen_posture

    _check_scale(scale)
    if abs(plane_tilt_deg) > 90:
        raise SoftlabError(f"--plane-tilt-deg {plane_tilt_deg} is outside ±90")
    sol = fingerpen_posture(scale, math.radians(plane_tilt_deg))
    d = sol.to_dict()
    if json_out:
        import json

        typer.echo(json.dumps(d, indent=2))
        return
    for f in FP_FINGERS:
        typer.echo(f"{f:7s} q = [{', '.join(f'{x:.4f}' for x in d['q_rad'][f])}] rad")
    typer.echo(f"contact error {1e3 * sol.contact_error:.3f} mm; tip clearances " + ", ".join(f"{k} {1e3 * v:.2f} mm" for k, v in sol.clearance.items()))
    if not sol.success:
        typer.echo("warning: the contact constraints are not met within 0.5 mm", err=True)


@app.command()
def sensitivity(
    n: int = typer.Option(10000, "--n", help="Number of sampled postures."),
    joint_sd_deg: float = typer.Option(3.0, "--joint-sd-deg", help="Joint-angle noise, standard deviation (deg)."),
    scale_sd: float = typer.Option(0.08, "--scale-sd", help="Log-normal spread of finger lengths (relative)."),
    per_finger: bool = typer.Option(True, "--per-finger/--uniform", help="Scale thumb, index and middle independently."),
    seed: int = typer.Option(0, "--seed", help="Random seed."),
    backend: str = typer.Option("numpy", "--backend", help="numpy (vectorised, the fast one) or torch (pytorch-kinematics on the URDF: an independent "
                               "cross-check, several times slower on CPU)."),
    json_out: bool = typer.Option(False, "--json", help="Print as JSON."),
) -> None:
    """FingerPen writing-plane section over a distribution of hand sizes and joint noise (batched)."""
    import math

    import numpy as np

    from softlab_plugins.hands.human_hand import batch
    from softlab_plugins.hands.human_hand.posture import fingerpen_posture

    if not 1 <= n <= 2_000_000:
        raise SoftlabError(f"--n {n} is outside 1..2000000")
    if backend not in ("numpy", "torch"):
        raise SoftlabError(f"unknown --backend '{backend}'", hint="use numpy or torch")
    q, s = batch.sample_postures(n, fingerpen_posture().q, math.radians(joint_sd_deg), scale_sd, seed, per_finger)
    res = (batch.fingerpen_batch if backend == "numpy" else batch.fingerpen_batch_torch)(q, s)
    semi = res["section_semi_axes"]
    # the major axis' angle from the transverse axis, folded to [0, 90] deg (axes have no sign)
    ang = np.degrees(np.abs(res["section_angle"]))
    out = {
        "n": n,
        "joint_sd_deg": joint_sd_deg,
        "scale_sd": scale_sd,
        "section_major_m_per_s": batch.summarize(semi[:, 0]),
        "section_minor_m_per_s": batch.summarize(semi[:, 1]),
        "section_area": batch.summarize(res["section_area"]),
        "major_angle_from_transverse_deg": batch.summarize(ang),
        "fraction_major_nearer_longitudinal": float(np.mean(ang > 45.0)),
    }
    if json_out:
        import json

        typer.echo(json.dumps(out, indent=2))
        return
    for key in ("section_major_m_per_s", "section_minor_m_per_s"):
        v = out[key]
        typer.echo(f"{key[:-8]}: mean {1e3 * v['mean']:.3f} mm/s (sd {1e3 * v['sd']:.3f}, 5–95 % {1e3 * v['q05']:.3f}–{1e3 * v['q95']:.3f})")
    a = out["major_angle_from_transverse_deg"]
    typer.echo(f"major axis from transverse: median {a['median']:.1f}° (5–95 % {a['q05']:.1f}–{a['q95']:.1f}°); "
               f"nearer the longitudinal axis in {100 * out['fraction_major_nearer_longitudinal']:.1f} % of postures")

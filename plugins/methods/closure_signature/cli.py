"""Closure Signature: compute a hand's CS from tracked points, simulate closures, choose one for an object.

Only typer is imported at module level; numpy, scipy, mujoco and matplotlib
load inside the commands that need them.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Optional

import typer

app = typer.Typer(
    help="Closure Signature (thesis ch. 1): compute, simulate and select closures of soft hands.",
    no_args_is_help=True,
    add_completion=False,
    rich_markup_mode=None,
    pretty_exceptions_enable=False,
)


def _vec(v, fmt="{:.4f}") -> str:
    return "[" + ", ".join(fmt.format(float(x)) for x in v) + "]"


def _parse_frames(text: str):
    from softlab.errors import SoftlabError

    try:
        a, b = text.split(":")
        a, b = int(a), int(b)
    except ValueError:
        raise SoftlabError(f"--frames must be FIRST:LAST (frame numbers of the file), got '{text}'",
                           hint="e.g. --frames 1:240") from None
    if a >= b:
        raise SoftlabError(f"--frames {text}: the first frame must come before the last", hint="e.g. --frames 1:240")
    return a, b


def _report(cs, header: str, extra: list[str] | None = None) -> None:
    lines = [header]
    lines.append(f"  v_CS  = {_vec(cs.v_cs)}   (unit vector; sign: largest component positive)")
    lines.append(f"  o_h   = {_vec(cs.o_h * 1000, '{:.1f}')} mm")
    lines.append(f"  eigenvalues of U = {_vec(cs.eigenvalues)}")
    if cs.planar:
        lines.append(f"  fit: planar transform (6 unknowns), plane normal {_vec(cs.plane_normal)}")
    else:
        lines.append("  fit: affine transform (12 unknowns), Eq. 1.3 least squares")
    lines.append(f"  fit residual (RMS over points) = {cs.residual_rms * 1000:.2f} mm")
    lines += extra or []
    for w in cs.warnings:
        lines.append(f"  warning: {w}")
    typer.echo("\n".join(lines))


@app.command("compute")
def compute(
    file: Path = typer.Argument(..., help="TRC file, or long CSV with columns frame, point, x, y, z"),
    points: Optional[str] = typer.Option(None, "--points", help="comma-separated point names to use (default: all)"),
    frames: Optional[str] = typer.Option(None, "--frames", help="FIRST:LAST frame numbers of the file (inclusive): the sub-motion"),
    planar: bool = typer.Option(False, "--planar", help="fit the planar transform (6 unknowns) even when the points span 3-D"),
    units: Optional[str] = typer.Option(None, "--units", help="length unit of a CSV file: mm, cm or m (default m); TRC files state theirs"),
    max_gap: int = typer.Option(10, "--max-gap", help="longest gap (frames) filled by linear interpolation"),
    as_json: bool = typer.Option(False, "--json", help="print JSON (lengths in mm)"),
    plot: Optional[Path] = typer.Option(None, "--plot", help="write the Fig. 1.3-style plot to this PNG"),
) -> None:
    """The CS of a recorded closing motion (initial→final fit, o_h over all frames)."""
    from .io import read_motion
    from .model import closure_signature

    names = [p.strip() for p in points.split(",") if p.strip()] if points else None
    data = read_motion(file, units=units, max_gap=max_gap, points=names)
    window = None
    if frames:
        a, b = _parse_frames(frames)
        window = (data.frame_index(a), data.frame_index(b))
    cs = closure_signature(data.positions, window=window, planar=True if planar else None, points=data.names)
    f0, f1 = int(data.frames[cs.window[0]]), int(data.frames[cs.window[1]])
    filled = [f"{n}: frames {', '.join(f'{a}-{b}' for a, b in r)}" for n, r in data.filled.items()]
    if plot:
        from .plot import plot_cs

        plot_cs(data.positions, cs, plot, title=str(file), points=data.names)
    if as_json:
        out = cs.to_dict("mm")
        out.update({"file": str(file), "frames": [f0, f1], "units_in_file": data.units_in_file,
                    "frame_of_reference": "the file's", "interpolated": data.filled})
        typer.echo(json.dumps(out, indent=2))
        return
    extra = [f"  interpolated gaps: {'; '.join(filled)}"] if filled else []
    if plot:
        extra.append(f"  plot: {plot}")
    _report(cs, f"Closure Signature of {file}: {cs.n_points} points ({', '.join(data.names)}), "
                f"frames {f0}-{f1}, in the file's frame (file units {data.units_in_file}, shown in mm)", extra)


@app.command("simulate")
def simulate(
    hand: str = typer.Option(..., "--hand", help="pisa_iit_softhand or rbo_hand2"),
    closure: str = typer.Option(..., "--closure", help="heavy_wrap, precision (SoftHand) or lateral_pinch (RBO Hand 2)"),
    side: Optional[str] = typer.Option(None, "--side", help="right or left (the SoftHand has both)"),
    as_json: bool = typer.Option(False, "--json", help="print JSON (lengths in mm)"),
    plot: Optional[Path] = typer.Option(None, "--plot", help="write the Fig. 1.3-style plot to this PNG"),
    trc: Optional[Path] = typer.Option(None, "--save-trc", help="also write the tracked points as a TRC file (mm)"),
    start: Optional[float] = typer.Option(None, "--start", help="starting input in [0, 1) instead of the closure's pre-shape"),
) -> None:
    """Close a hand model in free space in MuJoCo, track its reference points and compute the CS."""
    from .simulate import simulate_closure

    r = simulate_closure(hand, closure, side, start=start)
    if plot:
        from .plot import plot_cs

        plot_cs(r.trajectories, r.cs, plot, title=f"{hand} {r.side}: {closure} (simulated)", points=r.points)
    if trc:
        from .io import write_trc

        write_trc(trc, r.points, r.trajectories, rate=1.0 / (r.t[1] - r.t[0]))
    if as_json:
        typer.echo(json.dumps(r.to_dict(), indent=2))
        return
    extra = [f"  simulated {r.sim_time:.2f} s in {r.wall_time:.2f} s wall ({r.sim_time / max(r.wall_time, 1e-9):.0f}x real time), "
             f"{len(r.t)} frames, {'settled' if r.settled else 'not settled at the time limit'}"]
    if r.comparison:
        c = r.comparison
        extra.append(f"  thesis (same frame): v_CS {_vec(c['thesis_v_cs'])}, o_h {_vec(c['thesis_o_h_mm'], '{:.0f}')} mm; "
                     f"angle {c['angle_deg']:.1f} deg, o_h distance {c['o_h_distance_mm']:.1f} mm (models not tuned to it)")
    if plot:
        extra.append(f"  plot: {plot}")
    _report(r.cs, f"Closure Signature of the simulated {closure} of {hand} ({r.side}), reference points "
                  f"{', '.join(r.points)}, in the wrist frame (x middle finger, z back of the hand)", extra)


@app.command("select")
def select(
    hand: str = typer.Option(..., "--hand", help="pisa_iit_softhand or rbo_hand2"),
    obj: Optional[str] = typer.Option(None, "--object", help="an object of the thesis's Table 1.1, e.g. small_cube"),
    size_mm: Optional[float] = typer.Option(None, "--size", help="object width along the grasp direction (mm)"),
    rule: str = typer.Option("size", "--rule", help="size (closest CS aperture above the object) or thesis (heavy wrap unless small)"),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """Choose the closure of a hand for an object (§1.2.2), from the hand's simulated closures."""
    from softlab.errors import SoftlabError

    from .library import build_library, object_size, select_closure

    if (obj is None) == (size_mm is None):
        raise SoftlabError("give either --object NAME or --size MM", hint="e.g. --object small_cube")
    size = object_size(obj) if obj else size_mm / 1000.0
    lib = build_library(hand)
    chosen, warnings = select_closure(lib, size, rule=rule)
    if as_json:
        typer.echo(json.dumps({"chosen": chosen.name, "size_mm": size * 1000, "rule": rule,
                               "library": [c.to_dict() for c in lib], "warnings": warnings}, indent=2))
        return
    for c in lib:
        typer.echo(f"  {c.name:14s} {c.kind:9s} aperture {c.aperture * 1000:6.1f} mm  closed {c.closed_width * 1000:6.1f} mm")
    for w in warnings:
        typer.echo(f"  warning: {w}", err=True)
    typer.echo(f"{hand}: {chosen.name} for an object of {size * 1000:.0f} mm (rule: {rule})")


@app.command("align")
def align(
    hand: str = typer.Option(..., "--hand", help="pisa_iit_softhand or rbo_hand2"),
    closure: str = typer.Option(..., "--closure", help="the closure whose CS is aligned"),
    side: Optional[str] = typer.Option(None, "--side", help="right or left"),
    grasp: str = typer.Option(..., "--grasp", help="grasp centre o_NN as X,Y,Z in the world frame (mm; z up from the table)"),
    angle: float = typer.Option(..., "--angle", help="grasp direction v_NN: angle about z from the world x axis (deg)"),
    no_tilt: bool = typer.Option(False, "--no-tilt", help="the arm cannot tilt the hand: give up alpha, keep theta (§1.4.2)"),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """CS-alignment (and the S-alignment baseline) of a hand over a planned grasp; the hand starts palm down."""
    import numpy as np

    from softlab.errors import SoftlabError

    from .alignment import cs_alignment, s_alignment
    from .simulate import simulate_closure

    try:
        o_nn = np.array([float(x) for x in grasp.split(",")]) / 1000.0
        assert o_nn.shape == (3,)
    except (ValueError, AssertionError):
        raise SoftlabError(f"--grasp must be X,Y,Z in mm, got '{grasp}'", hint="e.g. --grasp 500,0,40") from None
    r = simulate_closure(hand, closure, side)
    # palm down over the table: the wrist frame's z (back of the hand) is the world's up, so the
    # CS's coordinates are the world's until the alignment moves the hand
    a = np.radians(angle)
    v_nn = np.array([np.cos(a), np.sin(a), 0.0])
    feasible = (lambda T: abs(T[2, 2] - 1.0) < 1e-9) if no_tilt else None
    cs_al = cs_alignment(r.cs.v_cs, r.cs.o_h, v_nn, o_nn, feasible=feasible)
    s_al = s_alignment(np.array([1.0, 0, 0]), r.cs.o_h, v_nn, o_nn)
    if as_json:
        typer.echo(json.dumps({"v_cs": r.cs.v_cs.tolist(), "o_h_mm": (r.cs.o_h * 1000).tolist(),
                               "cs_alignment": cs_al.to_dict(), "s_alignment": s_al.to_dict(),
                               "translation_unit": "m"}, indent=2))
        return
    for al in (cs_al, s_al):
        name = "CS-alignment" if al.method == "cs" else "S-alignment "
        note = " (alpha given up)" if al.alpha_dropped else ""
        typer.echo(f"{name}: alpha {np.degrees(al.alpha):7.2f} deg about {_vec(al.axis, '{:.3f}')}{note}, "
                   f"theta {np.degrees(al.theta):7.2f} deg about z{' (theta + 180)' if al.flipped else ''}, "
                   f"translation {_vec(al.T[:3, 3] * 1000, '{:.1f}')} mm")


@app.command("plan-grasp")
def plan_grasp(
    depth: Path = typer.Argument(..., help="depth image: .npy 2-D array in metres (0 = no return)"),
    hand: str = typer.Option(..., "--hand", help="pisa_iit_softhand or rbo_hand2"),
    side: Optional[str] = typer.Option(None, "--side", help="right or left (the SoftHand has both)"),
    alignment: str = typer.Option("cs", "--alignment", help="cs (CS-alignment) or s (middle finger along the grasp)"),
    closure: Optional[str] = typer.Option(None, "--closure", help="the closure to align (default: chosen by the actual width)"),
    width_mm: Optional[float] = typer.Option(None, "--width", help="jaw opening to plan for (mm; default: the closure's aperture, or the hand's widest)"),
    camera_height: float = typer.Option(0.6, "--camera-height", help="camera above the table, looking straight down (m)"),
    fovy: float = typer.Option(45.0, "--fovy", help="vertical field of view (deg), square pixels, centred"),
    intrinsics: Optional[Path] = typer.Option(None, "--intrinsics", help="JSON file: fx, fy, cx, cy (px), optional camera_pose (4x4 world-from-camera)"),
    seed: int = typer.Option(0, "--seed", help="seed of the planner's random generator"),
    gqcnn: Optional[Path] = typer.Option(None, "--gqcnn", help="score with a GQ-CNN from this local weights file"),
    plot: Optional[Path] = typer.Option(None, "--plot", help="write a Fig. 1.7/1.11-style overlay to this PNG"),
    as_json: bool = typer.Option(False, "--json", help="print JSON (metres, radians, world frame)"),
) -> None:
    """Plan a top-down grasp on a depth image (Dex-Net 2.0 CEM) and align a hand's closure to it (§1.2).
    Exit code 1 when no grasp is found."""
    from softlab_plugins.grasp_planning.command import describe, plan_and_align

    out, result, K, pose, image = plan_and_align(
        depth, hand=hand, side=side, alignment=alignment, closure=closure, width_mm=width_mm,
        camera_height=camera_height, fovy=fovy, intrinsics=intrinsics, seed=seed, gqcnn=gqcnn)
    if plot:
        from softlab_plugins.grasp_planning.plot import plot_plan

        plot_plan(image, K, pose, result, plot, hand=out.get("hand"), title=f"{depth.name}: {hand}")
    typer.echo(json.dumps(out, indent=2) if as_json else describe(out) + (f"\n  plot: {plot}" if plot else ""))
    if out["grasp"] is None:
        raise typer.Exit(1)


@app.command("depth")
def depth_export(
    run_id: str = typer.Argument(..., metavar="RUN", help="a run of a ch. 1 tabletop protocol (its `depth` stream)"),
    out: Path = typer.Option(..., "--out", help="directory for the files (created)"),
    fmt: str = typer.Option("png", "--format", help="png (16-bit, millimetres) or npy (float32, metres)"),
    trial: Optional[int] = typer.Option(None, "--trial", help="only this trial index (default: every trial)"),
    store: Optional[Path] = typer.Option(None, "--store", help="store file (default $SOFTLAB_STORE or "
                                         "./softlab-store.sqlite)"),
) -> None:
    """Write the depth images a tabletop run recorded, one file per attempt (trial-INDEX-ATTEMPT.png|npy),
    e.g. for `softlab cs plan-grasp`."""
    from softlab.errors import SoftlabError

    if fmt not in ("png", "npy"):
        raise SoftlabError(f"unknown --format '{fmt}'", hint="use --format png or --format npy")
    if trial is not None and trial < 0:
        raise SoftlabError(f"--trial must be a trial index (0 or more), got {trial}")
    from softlab.store.read import read_store
    from softlab_plugins.worlds.tabletop.depth import depth_from_rows, save_depth_npy, save_depth_png

    with read_store(store) as r:
        rid = r.resolve(run_id)
        if "depth" not in r.streams(rid):
            raise SoftlabError(f"run {rid} recorded no depth images (no `depth` stream)",
                               hint="a ch. 1 tabletop protocol (method tabletop_grasp, record_depth: true) records them")
        frame = r.stream(rid, "depth", index=trial)
    if frame.empty:
        raise SoftlabError(f"run {rid} has no depth image of trial {trial}")
    out.mkdir(parents=True, exist_ok=True)
    save = save_depth_png if fmt == "png" else save_depth_npy
    for (index, attempt), rows in frame.groupby(["index", "attempt"], sort=True):
        path = out / f"trial-{int(index):04d}-{int(attempt)}.{fmt}"
        save(path, depth_from_rows(rows))
        typer.echo(str(path))


@app.command("models")
def models(
    out: Path = typer.Option(Path("devices/hands"), "--out", help="directory for the MJCF files"),
) -> None:
    """Regenerate the hands' MJCF files from their Python models."""
    from softlab_plugins.hands.pisa_iit_softhand.model import write_models as w1
    from softlab_plugins.hands.rbo_hand2.model import write_models as w2

    out.mkdir(parents=True, exist_ok=True)
    for p in w1(out) + w2(out):
        typer.echo(str(p))


def main() -> None:  # pragma: no cover - convenience for `python -m`
    from softlab.cli.app import main as softlab_main

    softlab_main(["cs", *sys.argv[1:]])

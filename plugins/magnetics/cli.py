"""Magnet design calculator (thesis ch. 2): dipole wrench, magnet moments, U-core lift, magnetic funnels.

``softlab magnet dipole`` gives the field, force, torque and energy of two
point dipoles (Eqs. 2.3-2.5); ``moment`` the moment of an electromagnet
(N i S plus its core, Eq. 2.6) or of a permanent cylinder or block;
``ucore`` the gap field and pull of a U-core on a soft plate and the gap at
which it lifts a mass (§2.2.2); ``funnel`` the sequence of least-energy steps
of Eq. 2.1 (Fig. 2.1). SI units everywhere: m, A, T, A·m², N, N·m, J, kg.
Convention: r is the position of dipole 2 relative to dipole 1; B is the
field of dipole 1 at dipole 2; F and tau act on dipole 2.

Only typer is imported at module level; numpy loads inside the commands,
matplotlib only for ``funnel --plot``.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import typer

from softlab.errors import SoftlabError

CONVENTION = (
    "SI units (m, A, T, A·m², N, N·m, J). r is the position of dipole 2 relative to dipole 1; "
    "B is the field of dipole 1 at dipole 2; F and tau act on dipole 2 (the force on dipole 1 is -F)."
)

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    rich_markup_mode=None,
    pretty_exceptions_enable=False,
    help="Magnet design calculator (thesis ch. 2, Eqs. 2.1-2.6). " + CONVENTION,
)
moment_app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    rich_markup_mode=None,
    help="Magnetic moment (A·m²) of an electromagnet or a permanent magnet, from M_r = B_r/mu0 (Eq. 2.6).",
)
app.add_typer(moment_app, name="moment", short_help="Moment of an electromagnet or a permanent magnet (Eq. 2.6).")

#: above this a remanence is no permanent magnet or core (NdFeB N52 ≈ 1.45 T; FeCo saturates near 2.4 T)
MAX_REMANENCE = 3.0


# -- parsing: every number from the command line is checked here ----------------------------------


def parse_vector(text: str, flag: str) -> list[float]:
    """``"x,y,z"`` → three finite floats, or a SoftlabError naming the flag."""
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) != 3 or any(p == "" for p in parts):
        raise SoftlabError(f"{flag} needs 3 comma-separated numbers X,Y,Z, got {text!r}", hint=f"e.g. {flag} 0,0,0.3")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise SoftlabError(f"{flag} must be numbers X,Y,Z, got {text!r}", hint=f"e.g. {flag} 0,0,0.3") from None
    if not all(math.isfinite(v) for v in values):
        raise SoftlabError(f"{flag} must be finite numbers (no nan or inf), got {text!r}")
    return values


def check(value: float | None, flag: str, unit: str, *, low: float | None = 0.0, strict: bool = True,
          high: float | None = None, high_why: str = "") -> float | None:
    """A finite scalar within its range (``low`` exclusive when ``strict``), or a SoftlabError naming the flag."""
    if value is None:
        return None
    if not math.isfinite(value):
        raise SoftlabError(f"{flag} must be a finite number ({unit}), got {value}")
    if low is not None and (value <= low if strict else value < low):
        word = "positive" if (strict and low == 0) else ("zero or positive" if low == 0 else f"above {low:g}")
        raise SoftlabError(f"{flag} must be {word} ({unit}), got {value:g}")
    if high is not None and value > high:
        raise SoftlabError(f"{flag} {value:g} {unit} is out of range (at most {high:g} {unit}{high_why})")
    return value


def number(text: str | None, flag: str, unit: str, **limits) -> float | None:
    """A scalar option's text → a checked float (see :func:`check`), or a SoftlabError naming the flag."""
    if text is None:
        return None
    try:
        value = float(str(text).strip())
    except ValueError:
        raise SoftlabError(f"{flag} must be a number ({unit}), got {text!r}") from None
    return check(value, flag, unit, **limits)


def warn_length(value: float | None, flag: str) -> None:
    """Lengths are in metres; a magnet over a metre is most likely a length given in mm."""
    if value is not None and value > 1.0:
        sys.stderr.write(f"warning: {flag} {value:g} m is over a metre: lengths are in metres (10 mm is 0.01)\n")


def _remanence(text: str | None, flag: str, *, strict: bool) -> float | None:
    return number(text, flag, "T", strict=strict, high=MAX_REMANENCE,
                 high_why="; NdFeB N52 has about 1.45 T, iron-silicon cores about 0.5 T")


def _fmt(values) -> str:
    return "[" + ", ".join(f"{float(v) + 0.0:.8g}" for v in values) + "]"  # + 0.0 turns -0 into 0


def _emit(as_json: bool, data: dict, lines: list[str]) -> None:
    typer.echo(json.dumps(data) if as_json else "\n".join(lines))


# -- dipole ---------------------------------------------------------------------------------------


@app.command("dipole", short_help="B, F, tau, U of two point dipoles (Eqs. 2.3-2.5).", help="Field, force, torque and energy of two point dipoles (Eqs. 2.3-2.5). " + CONVENTION)
def dipole(
    m1: str = typer.Option(..., "--m1", metavar="MX,MY,MZ", help="moment of dipole 1, MX,MY,MZ (A·m²)"),
    m2: str = typer.Option(..., "--m2", metavar="MX,MY,MZ", help="moment of dipole 2, MX,MY,MZ (A·m²)"),
    r: str = typer.Option(..., "--r", metavar="RX,RY,RZ", help="position of dipole 2 relative to dipole 1, RX,RY,RZ (m)"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
) -> None:
    import numpy as np

    from softlab_plugins.magnetics import physics as ph

    v1, v2, vr = parse_vector(m1, "--m1"), parse_vector(m2, "--m2"), parse_vector(r, "--r")
    dist = math.sqrt(sum(x * x for x in vr))
    if dist == 0.0:
        raise SoftlabError("--r must not be zero: two dipoles cannot sit at the same point", hint="e.g. --r 0.025,0.01,0.004 (m)")
    b = ph.dipole_field(v1, vr)
    f, tau = ph.dipole_wrench(v1, v2, vr)
    u = float(ph.dipole_energy(v1, v2, vr))
    radial = float(np.dot(f, vr) / dist)
    kind = "attract" if radial < 0 else ("repel" if radial > 0 else "neither attract nor repel")
    data = {
        "B": [float(x) for x in b],
        "F": [float(x) for x in f],
        "tau": [float(x) for x in tau],
        "U": u,
        "distance": dist,
        "F_radial": radial,
        "units": {"B": "T", "F": "N", "tau": "N*m", "U": "J", "distance": "m", "F_radial": "N"},
        "convention": CONVENTION,
    }
    lines = [
        f"|r| = {dist:.6g} m",
        f"B (field of 1 at 2)   = {_fmt(b)} T   |B| = {np.linalg.norm(b):.6g} T",
        f"F (on 2, Eq. 2.4)     = {_fmt(f)} N   |F| = {np.linalg.norm(f):.6g} N",
        f"tau (on 2, Eq. 2.5)   = {_fmt(tau)} N·m",
        f"U = -m2·B             = {u:.8g} J",
        f"F along r = {radial:.6g} N: the dipoles {kind} (the force on dipole 1 is -F)",
    ]
    _emit(as_json, data, lines)


# -- moments --------------------------------------------------------------------------------------


@moment_app.command("electromagnet", short_help="N i S plus the core (Eq. 2.6).", help="Moment of a single-coil electromagnet: N i S + (B_r/mu0) V_core (Eq. 2.6), signed by the current.")
def moment_electromagnet(
    turns: str = typer.Option(..., "--turns", metavar="N", help="number of windings N"),
    current: str = typer.Option(..., "--current", metavar="I", help="coil current i (A); its sign sets the moment's sense"),
    area: str = typer.Option(..., "--area", metavar="S", help="coil cross-section S (m²), e.g. 133e-6"),
    core_br: str = typer.Option("0", "--core-br", metavar="B", help="remanence of the core B_r (T), e.g. 0.49 for iron-silicon"),
    core_volume: str = typer.Option("0", "--core-volume", metavar="V", help="core volume V (m³)"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
) -> None:
    from softlab_plugins.magnetics import physics as ph

    turns = number(turns, "--turns", "windings")
    current = number(current, "--current", "A", low=None)
    area = number(area, "--area", "m²")
    core_br = _remanence(core_br, "--core-br", strict=False)
    core_volume = number(core_volume, "--core-volume", "m³", strict=False)
    if (core_br > 0) != (core_volume > 0):
        raise SoftlabError("--core-br and --core-volume go together: the core adds (B_r/mu0) V",
                           hint="e.g. --core-br 0.49 --core-volume 2.66e-6, or neither for an air coil")
    solenoid = float(ph.electromagnet_moment(turns, current, area))
    total = float(ph.electromagnet_moment(turns, current, area, core_br, core_volume))
    data = {"moment": total, "solenoid": solenoid, "core": total - solenoid, "units": {"moment": "A*m^2"}}
    lines = [f"solenoid N i S    = {solenoid:.8g} A·m²"]
    if core_volume > 0:
        lines.append(f"core (B_r/mu0) V  = {total - solenoid:.8g} A·m²   (remanence only: a conservative estimate, §2.2.1)")
    lines.append(f"moment m_e        = {total:.8g} A·m²   (along the coil axis, right-hand rule)")
    _emit(as_json, data, lines)


@moment_app.command("permanent", short_help="(B_r/mu0) V of a cylinder or a block.", help="Moment (B_r/mu0) V of an axially magnetised cylinder or a block magnet (Eq. 2.6).")
def moment_permanent(
    shape: str = typer.Option(..., "--shape", metavar="cylinder|box", help="cylinder or box"),
    br: str = typer.Option(..., "--br", metavar="B", help="remanence B_r (T), e.g. 1.0 (the thesis's N52), 1.45 (a datasheet N52)"),
    diameter: str | None = typer.Option(None, "--diameter", metavar="D", help="cylinder diameter (m)"),
    height: str | None = typer.Option(None, "--height", metavar="H", help="cylinder height along its magnetisation (m)"),
    a: str | None = typer.Option(None, "--a", metavar="A", help="box side a (m)"),
    b: str | None = typer.Option(None, "--b", metavar="B", help="box side b (m)"),
    c: str | None = typer.Option(None, "--c", metavar="C", help="box side c (m)"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
) -> None:
    from softlab_plugins.magnetics import physics as ph

    br = _remanence(br, "--br", strict=True)
    diameter, height = number(diameter, "--diameter", "m"), number(height, "--height", "m")
    a, b, c = number(a, "--a", "m"), number(b, "--b", "m"), number(c, "--c", "m")
    if shape == "cylinder":
        if diameter is None or height is None or any(x is not None for x in (a, b, c)):
            raise SoftlabError("--shape cylinder takes --diameter and --height (m), not --a/--b/--c",
                               hint="e.g. --shape cylinder --br 1 --diameter 0.01 --height 0.005")
        for value, flag in ((diameter, "--diameter"), (height, "--height")):
            warn_length(value, flag)
        m = float(ph.cylinder_moment(br, diameter, height))
        volume = math.pi * diameter * diameter / 4 * height
    elif shape == "box":
        if a is None or b is None or c is None or diameter is not None or height is not None:
            raise SoftlabError("--shape box takes --a, --b and --c (m), not --diameter/--height",
                               hint="e.g. --shape box --br 1.3 --a 0.01 --b 0.01 --c 0.003")
        for value, flag in ((a, "--a"), (b, "--b"), (c, "--c")):
            warn_length(value, flag)
        m = float(ph.box_moment(br, a, b, c))
        volume = a * b * c
    else:
        raise SoftlabError(f"--shape must be cylinder or box, got {shape!r}")
    data = {"moment": m, "volume": volume, "magnetisation": br / ph.MU0, "units": {"moment": "A*m^2", "volume": "m^3", "magnetisation": "A/m"}}
    lines = [f"M_r = B_r/mu0 = {br / ph.MU0:.6g} A/m,  V = {volume:.6g} m³", f"moment m = M_r V = {m:.8g} A·m²"]
    _emit(as_json, data, lines)


# -- U-core ---------------------------------------------------------------------------------------


@app.command("ucore", short_help="U-core gap field, pull and lift gap (§2.2.2).", help="U-core electromagnet over a soft plate (§2.2.2): gap field mu0 N i/(2 l_g), pull mu0 N² i² A_g/(4 l_g²) (both poles), the gap at which it lifts --mass. SI units (m, m², A, T, N, kg).")
def ucore(
    turns: str = typer.Option(..., "--turns", metavar="N", help="number of windings N"),
    current: str = typer.Option(..., "--current", metavar="I", help="coil current i (A)"),
    gap_area: str = typer.Option(..., "--gap-area", metavar="A", help="area A_g of one pole face (m²), e.g. 1e-4 for 1 cm²"),
    gap: str = typer.Option(..., "--gap", metavar="G", help="gap l_g between each pole and the plate (m)"),
    mass: str | None = typer.Option(None, "--mass", metavar="M", help="mass of the object to lift (kg)"),
    g: str = typer.Option("9.81", "--g", metavar="G", help="gravity (m/s²)"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
) -> None:
    from softlab_plugins.magnetics import physics as ph

    turns = number(turns, "--turns", "windings")
    current = number(current, "--current", "A", low=None)
    gap_area = number(gap_area, "--gap-area", "m²")
    gap = number(gap, "--gap", "m")
    warn_length(gap, "--gap")
    mass = number(mass, "--mass", "kg")
    g = number(g, "--g", "m/s²")
    bg = float(ph.ucore_field(turns, current, gap))
    force = float(ph.ucore_force(turns, current, gap_area, gap))
    data: dict = {"B_gap": bg, "F": force, "units": {"B_gap": "T", "F": "N", "weight": "N", "lift_gap": "m"}}
    lines = [f"gap field B_g = {bg:.6g} T", f"pull F = {force:.8g} N"]
    if mass is not None:
        weight = mass * g
        lift = float(ph.ucore_lift_gap(turns, current, gap_area, mass, g))
        data.update({"weight": weight, "ratio": force / weight, "lifts": force >= weight, "lift_gap": lift})
        lines += [
            f"weight m g = {weight:.6g} N;  F / weight = {force / weight:.4g} ({100 * force / weight:.3g} %)",
            "it lifts the object" if force >= weight else "it does not lift the object",
            f"F equals the weight at l_g = {lift:.6g} m ({lift * 1000:.4g} mm): closer than that it lifts",
        ]
    pole = math.sqrt(gap_area)
    if gap > 0.5 * pole:
        note = (f"the gap ({gap:g} m) is not small beside the pole face (about {pole:.3g} m across): fringing "
                "spreads the field and the formula overestimates the pull")
        data["note"] = note
        lines.append("note: " + note)
    _emit(as_json, data, lines)


# -- funnel ---------------------------------------------------------------------------------------


@app.command("funnel", short_help="Least-energy steps of Eq. 2.1 (Fig. 2.1), --plot.", help="Magnetic funnels (Eq. 2.1, Fig. 2.1): from --start, step to the neighbour of least energy "
             "U = -m_moving·B_fixed until the point stays. " + "SI units (m, A·m², J); the moving magnet keeps its orientation.")
def funnel(
    m_moving: str = typer.Option(..., "--m-moving", metavar="MX,MY,MZ", help="moment of the moving magnet, MX,MY,MZ (A·m²)"),
    m_fixed: str = typer.Option(..., "--m-fixed", metavar="MX,MY,MZ", help="moment of the fixed magnet, MX,MY,MZ (A·m²)"),
    start: str = typer.Option(..., "--start", metavar="X,Y,Z", help="start of the moving magnet, X,Y,Z (m)"),
    fixed_at: str = typer.Option("0,0,0", "--fixed-at", metavar="X,Y,Z", help="position of the fixed magnet, X,Y,Z (m)"),
    step: str = typer.Option("0.001", "--step", metavar="S", help="radius of the neighbourhood I(p) (m)"),
    contact: str | None = typer.Option(None, "--contact", metavar="C", help="closest approach of the centres (m); default: --step"),
    max_steps: str = typer.Option("1000", "--max-steps", metavar="N", help="at most this many steps"),
    plot: Path | None = typer.Option(None, "--plot", metavar="OUT.png", help="write a Fig. 2.1-style figure (PNG, PDF or SVG)"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
) -> None:
    import numpy as np

    from softlab_plugins.magnetics import physics as ph

    vm, vf = parse_vector(m_moving, "--m-moving"), parse_vector(m_fixed, "--m-fixed")
    p0, c0 = np.array(parse_vector(start, "--start")), np.array(parse_vector(fixed_at, "--fixed-at"))
    step = number(step, "--step", "m")
    warn_length(step, "--step")
    contact = number(contact, "--contact", "m")
    limit = number(max_steps, "--max-steps", "steps", high=1e6)
    if limit != int(limit) or limit < 1:
        raise SoftlabError(f"--max-steps must be a whole number from 1 to 1000000, got {max_steps!r}")
    max_steps = int(limit)
    reach = step if contact is None else contact
    if np.linalg.norm(p0 - c0) < reach:
        raise SoftlabError(f"--start is within the contact distance ({reach:g} m) of the fixed magnet",
                           hint="start farther away or pass a smaller --contact")
    if plot is not None and plot.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise SoftlabError(f"--plot {plot}: the figure must be .png, .pdf or .svg")
    path = ph.funnel_path(p0, vm, vf, step, max_steps, c0, contact)
    energy = ph.dipole_energy(vf, vm, path - c0)
    final_distance = float(np.linalg.norm(path[-1] - c0))
    stopped = len(path) - 1 < max_steps or ph.funnel_step(path[-1], vm, vf, step, c0, contact).index == 0
    data = {
        "steps": len(path) - 1,
        "path": path.tolist(),
        "energy": energy.tolist(),
        "final": path[-1].tolist(),
        "final_distance": final_distance,
        "stopped": bool(stopped),
        "units": {"path": "m", "energy": "J", "final_distance": "m"},
    }
    lines = [
        f"{len(path) - 1} steps of {step:g} m from {_fmt(p0)} m",
        f"U: {energy[0]:.6g} J -> {energy[-1]:.6g} J",
        f"end {_fmt(path[-1])} m, {final_distance:.6g} m from the fixed magnet",
        "the point stays there (a funnel's tip)" if stopped else f"still moving after --max-steps {max_steps}",
    ]
    if plot is not None:
        from softlab_plugins.magnetics.plot import plot_funnel

        plot_funnel(path, vm, vf, step, c0, contact, plot)
        lines.append(f"figure written to {plot}")
        data["plot"] = str(plot)
    _emit(as_json, data, lines)


# -- chart (the design sweep's; implemented with the magnetic_actuation method) -----------------------


@app.command("chart", short_help="Design chart of a ch2_design_sweep run (PNG/PDF/SVG).",
             help="Plot P(guidance succeeds) of a design-sweep run (protocols/ch2_design_sweep.yaml) against the "
                  "displacement, one panel per permanent magnet, one line per electromagnet.")
def chart(
    run: str = typer.Argument(..., help="run id (or a unique prefix) of a design sweep"),
    out: Path = typer.Option(..., "--out", metavar="OUT.png", help="the chart to write (PNG, PDF or SVG)"),
    store: Path | None = typer.Option(None, "--store", help="store file (default $SOFTLAB_STORE or ./softlab-store.sqlite)"),
) -> None:
    from softlab_plugins.methods.magnetic_actuation.chart import chart_command

    typer.echo(chart_command(run, out, store))

"""Contact models, SP/EP corrections and gain sweeps of cooperative grasping from the terminal (SI units).

``softlab contact pressure`` evaluates the Extended Patch pressure law at the
plate's corners (Eqs. 4.4-4.9); ``softlab contact correction`` evaluates
Algorithm 1 (sp) or 2 (ep) for one contact wrench; ``softlab contact sweep``
runs the force controller against a lumped elastic contact for a gain
sensitivity table (sensitivity.py). Wrenches are
``FX,FY,FZ,MX,MY,MZ`` in N and N·m, the wrench the plate applies to the
object, in the patch frame (origin at the patch centre, z along the plate's
outward normal, x along side L1); ``--load-on-plate`` takes an F/T sensor's
reading (the opposite wrench) instead. Lengths are in m, pressures in Pa.
"""

from __future__ import annotations

import json
import math

import typer

from softlab.errors import SoftlabError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    rich_markup_mode=None,
    help="Contact models (Eqs. 4.3-4.9) and SP/EP corrections (Algs. 1, 2) of cooperative grasping. SI units.",
)


def parse_vector(text: str, n: int, what: str) -> list[float]:
    """``"a,b,c"`` → n finite floats, or a SoftlabError naming the flag."""
    parts = [p.strip() for p in str(text).replace(";", ",").split(",") if p.strip() != ""]
    if len(parts) != n:
        raise SoftlabError(f"{what} needs {n} comma-separated numbers, got {text!r}", hint=f"e.g. {what} " + ",".join(["0"] * n))
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise SoftlabError(f"{what} must be numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise SoftlabError(f"{what} must be finite numbers, got {text!r}")
    return values


def parse_polygon(text: str) -> list[list[float]]:
    """``"x1,y1;x2,y2;..."`` (m) → vertices."""
    verts = []
    for chunk in str(text).split(";"):
        if chunk.strip():
            verts.append(parse_vector(chunk, 2, "--polygon vertex"))
    if len(verts) < 3:
        raise SoftlabError("--polygon needs at least 3 vertices 'x,y' separated by ';'")
    return verts


def _finite_positive(value: float | None, what: str, unit: str) -> None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise SoftlabError(f"{what} must be positive ({unit}), got {value:g}")


def _patch(patch_text: str, polygon_text: str | None):
    from softlab_plugins.methods.cooperative_grasp.contact import polygon_patch, rectangle_patch

    if polygon_text:
        return polygon_patch(parse_polygon(polygon_text)), None
    l1, l2 = parse_vector(patch_text, 2, "--patch")
    return rectangle_patch(l1, l2), (l1, l2)


def _fmt(values) -> str:
    return "[" + ", ".join(f"{v + 0.0:.6g}" for v in values) + "]"  # + 0.0 turns -0 into 0


@app.command("pressure")
def pressure(
    wrench: str = typer.Option(..., "--wrench", help="contact wrench FX,FY,FZ,MX,MY,MZ (N, N*m), plate on object, patch frame"),
    patch: str = typer.Option("0.1,0.1", "--patch", help="plate sides L1,L2 (m), L1 along x"),
    polygon: str | None = typer.Option(None, "--polygon", help="convex patch 'x1,y1;x2,y2;...' (m) instead of --patch"),
    load_on_plate: bool = typer.Option(False, "--load-on-plate", help="the wrench is an F/T reading (object on plate)"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
) -> None:
    """Pressure at the plate's corners (Pa), p_min and whether contact holds (p > 0 everywhere, Eq. 4.9)."""
    import numpy as np

    from softlab_plugins.methods.cooperative_grasp.contact import pressure_at, pressure_coefficients

    w = parse_vector(wrench, 6, "--wrench")
    if load_on_plate:
        w = [-x for x in w]
    shape, _ = _patch(patch, polygon)
    p0, a, b = pressure_coefficients(w[2], w[3], w[4], shape)
    corners = pressure_at(w, shape, shape.vertices)
    p_min = float(np.min(corners))
    holds = bool(p_min > 0.0)
    if as_json:
        typer.echo(
            json.dumps(
                {
                    "corners": [[float(x), float(y)] for x, y in shape.vertices],
                    "pressure": [float(p) for p in corners],
                    "p_min": p_min,
                    "contact": holds,
                    "coefficients": {"p0": p0, "a": a, "b": b},
                    "units": {"pressure": "Pa", "corners": "m", "a": "Pa/m", "b": "Pa/m"},
                }
            )
        )
        return
    typer.echo(f"p = {p0 + 0.0:.6g} {a + 0.0:+.6g} x {b + 0.0:+.6g} y   (Pa, x and y in m)")
    for i, ((x, y), p) in enumerate(zip(shape.vertices, corners), start=1):
        typer.echo(f"P{i} ({x:+.4g}, {y:+.4g}) m: {p:.6g} Pa")
    typer.echo(f"p_min = {p_min:.6g} Pa")
    typer.echo("contact holds" if holds else "contact lost at a corner (p_min <= 0)")


@app.command("correction")
def correction(
    method: str = typer.Option(..., "--method", help="sp (Algorithm 1) or ep (Algorithm 2)"),
    wrench: str = typer.Option(..., "--wrench", help="contact wrench FX,FY,FZ,MX,MY,MZ (N, N*m), plate on object"),
    normal: str = typer.Option("0,0,1", "--normal", help="contact normal NX,NY,NZ, plate towards object"),
    fmin: float = typer.Option(..., "--fmin", help="lower bound of the normal force (N)"),
    fmax: float = typer.Option(..., "--fmax", help="upper bound of the normal force (N)"),
    mu_s: float = typer.Option(..., "--mu-s", help="estimated static friction coefficient"),
    mu_t: float | None = typer.Option(None, "--mu-t", help="estimated torsional friction coefficient (m); default mu_s x mean patch radius"),
    kmb: float | None = typer.Option(None, "--kmb", help="pressure-to-moment gain k_mb (m^3); default the patch's section modulus"),
    cs: float = typer.Option(1.0, "--cs", help="safety coefficient on mu_s, in (0, 1]"),
    ct: float = typer.Option(1.0, "--ct", help="safety coefficient on mu_t, in (0, 1]"),
    patch: str = typer.Option("0.1,0.1", "--patch", help="plate sides L1,L2 (m), for ep"),
    polygon: str | None = typer.Option(None, "--polygon", help="convex patch 'x1,y1;...' (m) instead of --patch"),
    load_on_plate: bool = typer.Option(False, "--load-on-plate", help="the wrench is an F/T reading (object on plate)"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
) -> None:
    """The correction e_c = [e_f (N), e_m (N*m)] of Algorithm 1 (sp) or 2 (ep) for one wrench."""
    from softlab_plugins.methods.cooperative_grasp import algorithms as alg
    from softlab_plugins.methods.cooperative_grasp.contact import torsional_friction_length, unit_normal

    if method not in ("sp", "ep"):
        raise SoftlabError(f"unknown method {method!r}", hint="--method sp (Single Point) or --method ep (Extended Patch)")
    w = parse_vector(wrench, 6, "--wrench")
    if load_on_plate:
        w = [-x for x in w]
    n = unit_normal(parse_vector(normal, 3, "--normal"))
    alg.check_force_band(fmin, fmax)
    alg.check_friction(mu_s, "--mu-s")
    alg.check_safety(cs, "--cs")
    alg.check_safety(ct, "--ct")
    _finite_positive(mu_t, "--mu-t", "m")
    _finite_positive(kmb, "--kmb", "m^3")
    shape, _ = _patch(patch, polygon)
    mu_s_eff = cs * mu_s
    if method == "sp":
        res = alg.single_point(w, n, fmin, fmax, mu_s_eff)
        mu_t_eff = None
    else:
        mu_t_eff = ct * (mu_t if mu_t is not None else torsional_friction_length(mu_s, shape))
        res = alg.extended_patch(w, n, fmin, fmax, mu_s_eff, mu_t_eff, kmb, patch=shape)
    if as_json:
        typer.echo(
            json.dumps(
                {
                    "method": method,
                    "e_f": [float(v) + 0.0 for v in res.e_f],
                    "e_m": [float(v) + 0.0 for v in res.e_m],
                    "f_n": res.f_n,
                    "f_t": res.f_t,
                    "m_n": res.m_n,
                    "p_min": None if math.isnan(res.p_min) else res.p_min,
                    "mu_s": mu_s_eff,
                    "mu_t": mu_t_eff,
                    "units": {"e_f": "N", "e_m": "N*m", "p_min": "Pa", "mu_t": "m"},
                }
            )
        )
        return
    typer.echo(f"method {method}: f_n = {res.f_n:.6g} N, f_t = {res.f_t:.6g} N, m_n = {res.m_n:.6g} N*m")
    if method == "ep":
        typer.echo(f"p_min = {res.p_min:.6g} Pa, mu_t = {mu_t_eff:.6g} m")
    typer.echo(f"e_f = {_fmt(res.e_f)} N")
    typer.echo(f"e_m = {_fmt(res.e_m)} N*m")


@app.command("sweep")
def sweep_command(
    param: str | None = typer.Option(None, "--param", help="one parameter to vary (k_f, k_m_sp, k_m_ep, k_mb, c_s, ...); default the standard sweep"),
    values: str | None = typer.Option(None, "--values", help="comma-separated values for --param (SI units)"),
    method: str = typer.Option("both", "--method", help="sp, ep or both"),
    seconds: float = typer.Option(6.0, "--seconds", help="simulated time per run (s)"),
    as_json: bool = typer.Option(False, "--json", help="print JSON rows"),
) -> None:
    """Gain sensitivity of the controller on a lumped elastic contact held by a person (a bench check)."""
    from softlab_plugins.methods.cooperative_grasp.controller import ControllerOptions, options_from
    from softlab_plugins.methods.cooperative_grasp.sensitivity import DEFAULT_SWEEP, sweep

    methods = {"both": ("sp", "ep"), "sp": ("sp",), "ep": ("ep",)}.get(method)
    if methods is None:
        raise SoftlabError(f"unknown method {method!r}", hint="--method sp, ep or both")
    if not (math.isfinite(seconds) and 0 < seconds <= 120):
        raise SoftlabError(f"--seconds must be in (0, 120], got {seconds:g}")
    if (param is None) != (values is None):
        raise SoftlabError("--param and --values go together")
    if param is None:
        params = DEFAULT_SWEEP
    else:
        if param not in ControllerOptions.model_fields:
            from softlab.errors import did_you_mean

            raise SoftlabError(f"unknown controller option {param!r}", hint=did_you_mean(param, ControllerOptions.model_fields))
        vals = [float(v) for v in parse_vector(values, len([x for x in values.split(",") if x.strip()]), "--values")]
        for v in vals:
            options_from(**{param: v})  # a clear error for a value the options refuse
        params = {param: tuple(vals)}
    rows = sweep(ControllerOptions(), params, methods, seconds)
    if as_json:
        typer.echo(json.dumps(rows))
        return
    head = f"{'param':8s} {'value':>9s} {'method':6s} {'t_band':>7s} {'t_slip':>7s} {'t_lift':>7s} {'detach':>7s} {'t_twist':>7s} {'v_peak':>7s} {'jerk':>7s} {'sparc':>7s}"
    typer.echo("times in s, v_peak in m/s, jerk rms in m/s^3, detach = largest patch fraction with p <= 0")
    typer.echo(head)
    for r in rows:
        typer.echo(
            f"{r['param']:8s} {r['value']:9.4g} {r['method']:6s} {r['t_band']:7.3f} {r['t_slip']:7.3f} {r['t_lift']:7.3f} "
            f"{r['max_detached']:7.3f} {r['t_twist']:7.3f} {r['v_peak']:7.3f} {r['jerk_rms']:7.2f} {r['sparc']:7.3f}"
        )

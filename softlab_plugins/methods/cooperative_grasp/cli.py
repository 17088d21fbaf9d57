"""Contact models and SP/EP corrections of cooperative grasping from the terminal (SI units).

``softlab contact pressure`` evaluates the Extended Patch pressure law at the
plate's corners (Eqs. 4.4-4.9); ``softlab contact correction`` evaluates
Algorithm 1 (sp) or 2 (ep) for one contact wrench. Wrenches are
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

"""`softlab plan FILE`: the expanded trial schedule of a protocol, touching no device."""

from __future__ import annotations

import json
from pathlib import Path

import typer

app = typer.Typer(add_completion=False)

WIDTH = 100


def _cut(text: str, width: int) -> str:
    return text if len(text) <= width else text[: max(0, width - 1)] + "…"


def plan_document(loaded, schedule, trials: bool = True) -> dict:
    """The stable JSON form of a plan (``trials=False``: without the trials, which plan_json streams)."""
    return {
        "format": 1,
        "protocol": loaded.protocol.name,
        "file": str(loaded.path) if loaded.path is not None else None,
        "sha256": loaded.sha256,
        "backend": loaded.backend,
        **(schedule.to_dict() if trials else schedule.head_dict()),
    }


def plan_json(loaded, schedule, chunk: int = 2000):
    """``json.dumps(plan_document(...), indent=2, sort_keys=True)`` in pieces: the trials one by one.

    "trials" is the last key in sorted order, so the document's head is
    dumped with an empty list and the trials are streamed into its place.
    """
    head = json.dumps({**plan_document(loaded, schedule, trials=False), "trials": []}, indent=2, sort_keys=True)
    end = '"trials": []\n}'
    assert head.endswith(end)
    if not len(schedule.trials):
        yield head
        return
    yield head[: -len("[]\n}")] + "[\n"
    out: list[str] = []
    for n, t in enumerate(schedule.trials):
        text = json.dumps(t.to_dict(), indent=2, sort_keys=True).replace("\n", "\n    ")
        out.append(("    " if n == 0 else ",\n    ") + text)
        if len(out) >= chunk:
            yield "".join(out)
            out = []
    out.append("\n  ]\n}")
    yield "".join(out)


def plan_text(loaded, schedule, participant: str | None = None) -> str:
    """A readable table of every trial (fits 100 columns), the assignments, then counts.

    ``participant`` shows only that participant's rows; assignments and counts stay whole.
    """
    return "\n".join(plan_lines(loaded, schedule, participant))


def plan_lines(loaded, schedule, participant: str | None = None):
    """plan_text's lines, one at a time: the trials are streamed, never listed (10^6 trials print in
    the memory of a few).

    The column widths come from the design (participants, phases, the cells'
    codes) when every trial is shown, and from the one participant's trials
    otherwise.
    """
    if participant is not None:
        trials = schedule.trials.of_participant(participant)
        n_shown = len(trials)
        pids = [participant] if trials else []
        phases = {t.phase for t in trials}
        code_texts = [",".join(t.codes.values()) for t in trials if t.codes]
    else:
        trials = schedule.trials
        n_shown = len(trials)
        summary = trials.cell_summary()
        pids = list(schedule.participants) if n_shown else []
        phases = {c["phase"] for c in summary}
        code_texts = [",".join(c["codes"].values()) for c in summary if c["codes"]]
    p = loaded.protocol
    yield (f"plan: {p.name}  seed {schedule.seed}  backend {loaded.backend}  "
           f"{len(schedule.trials)} trials, {len(schedule.participants)} participants"
           + (f"  (showing {participant})" if participant else ""))
    w_idx = max(3, len(str(n_shown - 1)) if n_shown else 3)
    w_pid = max([len("participant")] + [len(x) for x in pids])
    w_phase = min(16, max([5] + [len(x) for x in phases]))
    w_rep = 3
    w_opt = 3
    w_seed = 16
    has_codes = bool(code_texts)
    w_code = min(14, max([5] + [len(x) for x in code_texts])) if has_codes else 0
    fixed = w_idx + w_pid + w_phase + w_rep + w_opt + w_seed + (w_code + 1 if has_codes else 0) + 6
    w_lv = max(10, WIDTH - fixed)
    head = (f"{'#':>{w_idx}} {'participant':<{w_pid}} {'phase':<{w_phase}} {'rep':>{w_rep}} "
            f"{'levels':<{w_lv}} " + (f"{'codes':<{w_code}} " if has_codes else "") + f"{'opt':<{w_opt}} seed")
    yield head.rstrip()
    yield "-" * min(WIDTH, len(head))
    for t in trials:
        levels = " ".join(f"{k}={v}" for k, v in t.levels.items())
        codes = ",".join(f"{v}" for v in t.codes.values())
        yield (f"{t.index:>{w_idx}} {t.participant:<{w_pid}} {_cut(t.phase, w_phase):<{w_phase}} "
               f"{t.repetition:>{w_rep}} {_cut(levels, w_lv):<{w_lv}} "
               + (f"{_cut(codes, w_code):<{w_code}} " if has_codes else "")
               + f"{'opt' if t.optional else '':<{w_opt}} {t.seed:016x}")
    if schedule.assignments and (any(a.between for a in schedule.assignments)
                                 or any(a.order for a in schedule.assignments)):
        yield ""
        yield "assignments:"
        for a in schedule.assignments:
            parts = []
            if a.between:
                parts.append("group " + " ".join(f"{k}={v}" for k, v in a.between.items()))
            if a.order is not None:
                parts.append(f"{p.counterbalance.variable} order " + " → ".join(str(x) for x in a.order))
            yield _cut(f"  {a.participant}: " + "; ".join(parts), WIDTH)
    if schedule.codes:
        yield ""
        yield "blinding codes (operator only):"
        for var, mapping in schedule.codes.items():
            yield _cut(f"  {var}: " + ", ".join(f"{lv} → {c}" for lv, c in mapping.items()), WIDTH)
    counts = schedule.counts()
    yield ""
    yield (f"counts: {counts['trials']} trials ({counts['required']} required, "
           f"{counts['optional']} optional beyond gates), {counts['participants']} participants")
    for name, ph in counts["phases"].items():
        opt = f", {ph['optional']} optional" if ph["optional"] else ""
        yield f"  {name}: {ph['trials']} trials{opt}"
        for cell, c in ph["cells"].items():
            copt = f" ({c['optional']} optional)" if c["optional"] else ""
            yield _cut(f"    {cell or '(no variables)'}: {c['trials']}{copt}", WIDTH)
    yield ""
    yield "seeds are shown in hex; --json gives them as integers"


def _echo_lines(lines, chunk: int = 2000) -> None:
    """Write lines in batches (one write per line would dominate a 10^6-trial plan)."""
    out: list[str] = []
    for line in lines:
        out.append(line)
        if len(out) >= chunk:
            typer.echo("\n".join(out))
            out = []
    if out:
        typer.echo("\n".join(out))


@app.command()
def plan(
    file: Path = typer.Argument(..., help="Protocol file (YAML).", show_default=False),
    as_json: bool = typer.Option(False, "--json", help="Print the plan as one JSON document."),
    seed: int = typer.Option(None, "--seed", help="Run seed (default: the protocol's seed)."),
    backend: str = typer.Option(None, "--backend", help="sim or real (default: protocol, then rig)."),
    participant: str = typer.Option(None, "--participant", help="Show only this participant's trials."),
) -> None:
    """Print every trial (index, phase, participant, levels, code, seed, optional) and counts per cell."""
    from softlab.errors import Location, Problem, ProtocolError
    from softlab.protocol.loader import load_protocol
    from softlab.protocol.schedule import expand

    if seed is not None:
        from softlab.protocol.seeds import check_seed

        seed = check_seed(seed, "--seed")
    loaded = load_protocol(file, backend=backend)
    schedule = expand(loaded.protocol, seed=seed)
    if participant is not None and participant not in schedule.participants:
        from softlab.errors import did_you_mean

        raise ProtocolError([Problem(f"no participant '{participant}' in this plan", Location(str(file)),
                                     did_you_mean(participant, schedule.participants))])
    if as_json:
        for piece in plan_json(loaded, schedule):
            typer.echo(piece, nl=False)
        typer.echo("")
    else:
        _echo_lines(plan_lines(loaded, schedule, participant))

"""`softlab validate FILE...`: check protocol files and report every problem with file, line and key."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import typer

app = typer.Typer(add_completion=False)


def check_file(path: Path, backend: str | None = None) -> dict:
    """Validate one file: {"file", "ok", "trials", "problems": [Problem dicts]} (never raises)."""
    from softlab.errors import Location, Problem, ProtocolError, SoftlabError
    from softlab.protocol.loader import check_rig_text, check_text, is_rig_document
    from softlab.protocol.schedule import expand
    from softlab.protocol.yamlsrc import read_text

    file = str(path)
    problems: list[Problem] = []
    trials = None
    kind = "protocol"
    devices = None
    injected: dict[str, list[str]] = {}
    try:
        text = read_text(path, file)
        if is_rig_document(text):
            kind = "rig"
            rig, problems = check_rig_text(text, path=path, backend=backend, file=file)
            devices = len(rig.devices) if rig is not None else None
        else:
            loaded, problems = check_text(text, path=path, backend=backend, file=file)
            if loaded is not None:
                trials = len(expand(loaded.protocol).trials)
                from softlab.hardware.faults import declared_faults

                # said on the ok line: a protocol that injects faults is a rehearsal, not a session
                injected = {role: [f.kind for f, _, _ in items]
                            for role, items in declared_faults(loaded.rig, loaded.protocol).items()}
    except ProtocolError as exc:
        problems = list(exc.problems)
    except SoftlabError as exc:
        problems = list(exc.problems)
    except Exception as exc:  # a bug in softlab or a plugin: still no traceback for the user
        problems = [Problem(f"internal error while validating ({type(exc).__name__}: {exc})", Location(file),
                            "this is a bug; please report it with the file")]
    return {"file": file, "kind": kind, "ok": not problems, "trials": trials, "devices": devices,
            "injected_faults": injected,
            "problems": [p.to_dict() for p in problems],
            "_problems": problems}


@app.command()
def validate(
    files: list[Path] = typer.Argument(..., help="Protocol files (YAML).", show_default=False),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON document instead of text."),
    backend: str = typer.Option(None, "--backend", help="Validate for this backend (sim or real)."),
) -> None:
    """Check protocol (and rig) files; print every problem with file, line, column, key and a hint. Exit 2 if any."""
    results = [check_file(f, backend) for f in files]
    bad = any(not r["ok"] for r in results)
    if as_json:
        doc = {"ok": not bad, "files": [{k: v for k, v in r.items() if not k.startswith("_")} for r in results]}
        typer.echo(json.dumps(doc, indent=2))
    else:
        for r in results:
            if r["ok"] and r["kind"] == "rig":
                n = r["devices"]
                typer.echo(f"ok: {r['file']} (rig, {n} device{'s' if n != 1 else ''})")
            elif r["ok"]:
                inj = "; ".join(f"{role}: {', '.join(kinds)}" for role, kinds in r["injected_faults"].items())
                typer.echo(f"ok: {r['file']} ({r['trials']} trials)"
                           + (f"; faults injected (a rehearsal): {inj}" if inj else ""))
            else:
                for p in r["_problems"]:
                    sys.stderr.write(f"error: {p}\n")
        if bad:
            n = sum(len(r["problems"]) for r in results)
            nf = sum(1 for r in results if not r["ok"])
            sys.stderr.write(f"{n} problem{'s' if n != 1 else ''} in {nf} file{'s' if nf != 1 else ''}\n")
    if bad:
        raise typer.Exit(2)

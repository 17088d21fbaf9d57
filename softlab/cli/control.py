"""Control a running run from another terminal or a script: pause, resume, stop, abort a trial, e-stop.

``softlab control RUN ACTION`` sends one request over the run's control
socket (softlab.engine.control) and prints the run's state after it. The
run must be live on this machine, started by ``softlab run`` or ``softlab
resume`` with the same store. Exit codes: 0 done, 2 the run is not live,
has no socket, or refused the request (the line says why).
"""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

app = typer.Typer(add_completion=False, rich_markup_mode=None, pretty_exceptions_enable=False)

#: action -> (the control socket's operation, usage)
ACTIONS: dict[str, tuple[str, str]] = {
    "status": ("status", "status"),
    "pause": ("pause", "pause"),
    "resume": ("resume", "resume"),
    "stop": ("stop", "stop [REASON...]"),
    "abort": ("abort", "abort"),
    "estop": ("estop", "estop"),
    "ready": ("ready", "ready"),
    "note": ("note", "note TEXT..."),
    "verdict": ("verdict", "verdict INDEX success|failure"),
    "answer": ("answer", "answer PROMPT-ID VALUE..."),
}


def _args(action: str, words: list[str]) -> dict:
    from softlab.errors import SoftlabError

    usage = f"usage: softlab control RUN {ACTIONS[action][1]}"
    text = " ".join(words).strip()
    if action == "note":
        if not text:
            raise SoftlabError("note: no text given", hint=usage)
        return {"text": text}
    if action == "stop":
        return {"reason": text} if text else {}
    if action == "verdict":
        if len(words) != 2 or words[1] not in ("success", "failure") or not words[0].isdigit():
            raise SoftlabError(f"verdict: expected a trial index and success or failure, got '{text}'", hint=usage)
        return {"index": int(words[0]), "success": words[1] == "success"}
    if action == "answer":  # a pending prompt's id (softlab control RUN status lists them) and the answer
        if len(words) < 2:
            raise SoftlabError(f"answer: expected a prompt id and a value, got '{text}'", hint=usage)
        return {"id": words[0], "value": " ".join(words[1:])}
    if words:
        raise SoftlabError(f"{action} takes no arguments (got '{text}')", hint=usage)
    return {}


@app.command("control")
def control(
    run: str = typer.Argument(..., metavar="RUN", help="Run id or a unique prefix (see `softlab runs`)."),
    action: str = typer.Argument(..., metavar="ACTION",
                                 help="status, pause, resume, stop, abort, estop, ready, note TEXT, "
                                      "verdict INDEX success|failure, answer PROMPT-ID VALUE"),
    words: Optional[List[str]] = typer.Argument(None, metavar="ARGS", help="the action's arguments"),
    store: Optional[Path] = typer.Option(
        None, "--store", help="Store file (SQLite); default $SOFTLAB_STORE or ./softlab-store.sqlite."
    ),
    who: Optional[str] = typer.Option(None, "--who", help="Who is acting, as the run records it "
                                      "(default user@host via softlab control)."),
) -> None:
    """Control a running run from another terminal: pause, resume, stop, abort a trial, e-stop."""
    from softlab.engine.control_client import ControlClient, ControlUnavailable
    from softlab.errors import SoftlabError, did_you_mean
    from softlab.states import FINAL_STATES
    from softlab.store.read import read_store

    if action not in ACTIONS:
        raise SoftlabError(f"unknown action '{action}'", hint=did_you_mean(action, list(ACTIONS)))
    args = _args(action, list(words or []))
    with read_store(store) as reader:
        run_id = reader.resolve(run)  # unknown ids: SoftlabError with a hint
        status = str(reader.run(run_id, schedule=False).get("status") or "")
    client = ControlClient(store, run_id, who=who)
    try:
        try:
            reply = client.request(ACTIONS[action][0], **args)
        except ControlUnavailable as exc:
            if status in FINAL_STATES:
                raise SoftlabError(f"run {run_id} is not live: it ended {status}",
                                   hint=f"softlab show {run_id}" + ("" if status == "done" else
                                                                   f"; softlab resume {run_id}")) from None
            raise
    finally:
        client.close()
    if action == "status":
        pending = reply.get("pending") or []
        typer.echo(f"run {run_id}: {reply.get('state', '?')} (pid {reply.get('pid', '?')})")
        for d in pending:
            data = d.get("data") or {}
            typer.echo(f"  waiting: {d.get('kind', '?')} {data.get('id', '')} {d.get('message', '')}".rstrip())
        return
    typer.echo(f"{action}: sent; run {run_id} is {reply.get('state', '?')}")

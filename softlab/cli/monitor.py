"""Watch a run live (or read a finished one) in the terminal UI.

``softlab monitor RUN`` reads the store: it works for a running run (it
polls the run's events and trials by id) and for a finished one. When the
run is live on this machine its keys (pause, resume, stop, abort, verdicts,
e-stop) reach the engine through the run's control socket
(softlab.engine.control); otherwise it is read-only and says so.
``--view participant`` shows the participant-facing view (codes and
instructions only) for a second screen.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

app = typer.Typer(add_completion=False, rich_markup_mode=None, pretty_exceptions_enable=False)


@app.command("monitor")
def monitor(
    run: str = typer.Argument(..., metavar="RUN", help="Run id or a unique prefix (see `softlab runs`)."),
    store: Optional[Path] = typer.Option(
        None, "--store", help="Store file (SQLite); default $SOFTLAB_STORE or ./softlab-store.sqlite."
    ),
    view: str = typer.Option("operator", "--view", help="operator (levels, metrics) or participant (codes only)."),
) -> None:
    """Watch a run live (or read a finished one) in the terminal UI."""
    from softlab.errors import SoftlabError, did_you_mean

    if view not in ("operator", "participant"):
        raise SoftlabError(f"unknown view '{view}'", hint=did_you_mean(view, ["operator", "participant"]))
    from softlab.store.read import read_store

    # no store, a directory, a file that is no softlab store ...: one line, exit code 2, before any screen
    reader = read_store(store)
    with reader:
        run = reader.resolve(run)  # unknown ids: SoftlabError with a hint
        info = reader.run(run, schedule=False)  # that the run is there; the monitor reads the rest itself
        control = _control(store, run, str(info.get("status") or ""))

        from softlab.tui import launch_monitor

        launch_monitor(run, store, participant_view=(view == "participant"), reader=reader, control=control)
    reader.raise_if_damaged()  # a damaged store: the monitor showed what it could; the damage, after it


def _control(store: Optional[Path], run: str, status: str):
    """A client of the live run's control socket, or None (a finished run, or no socket: read-only)."""
    from softlab.states import FINAL_STATES

    if status in FINAL_STATES:
        return None
    from softlab.engine.control_client import ControlClient, ControlUnavailable, default_who

    try:
        return ControlClient(store, run, who=default_who("softlab monitor")).connect()
    except ControlUnavailable:
        return None

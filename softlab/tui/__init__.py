"""The live terminal UI, the only package that imports textual (lazily, inside these functions).

- :func:`launch_live` watches and controls a run started with
  ``softlab.engine.runner.start_run`` (the engine keeps its own thread).
- :func:`launch_monitor` watches a run through the store (``softlab monitor``), and controls it through
  the run's control socket when it is live (softlab.engine.control).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

_live_app: Any = None  # the live monitor of this process while launch_live runs (for leave_live)


def leave_live() -> None:
    """Make the live monitor of this process leave, from any thread or a signal handler.

    `softlab run` calls it on SIGTERM / SIGHUP after stopping the run: a monitor whose terminal hung up
    (an ssh link dropped, a tmux server killed) cannot be left with a key, and without this it would go on
    drawing into nothing. The app's own loop does the exit (``call_soon_threadsafe`` wakes it).
    """
    app = _live_app
    loop = getattr(app, "_loop", None) if app is not None else None
    if loop is not None:
        try:
            loop.call_soon_threadsafe(app.exit)
        except RuntimeError:  # the loop closed meanwhile: the app has left already
            pass


def launch_live(handle: Any, participant_view: bool | None = None) -> None:
    """Run the monitor in this thread for a running engine; return when the app exits.

    Leaving while the run is still going asks first (stop the run, or stay);
    should the app end any other way with the run still going, the run is
    stopped cleanly here and waited for, so no recorded data is lost.
    """
    from softlab.states import FINAL_STATES, IllegalRequest
    from softlab.tui.app import SoftlabApp
    from softlab.tui.sources import LiveSource

    global _live_app
    source = LiveSource(handle)
    app = SoftlabApp(source, participant_view=participant_view)
    _live_app = app
    try:
        app.run()
    finally:
        _live_app = None
        source.close()
        if str(getattr(handle, "state", "")) not in FINAL_STATES:
            try:
                handle.stop()
            except IllegalRequest:  # the run ended meanwhile: nothing left to stop
                pass
        wait = getattr(handle, "wait", None)
        if callable(wait):
            wait(timeout=60)


def launch_monitor(
    run_id: str, store_path: str | Path | None = None, participant_view: bool = False, reader: Any = None,
    control: Any = None,
) -> None:
    """Watch a run (running or finished) by reading the store; read-only unless ``control`` is given.

    ``reader`` is an open ``softlab.store.read.StoreReader`` to reuse (one is opened on ``store_path`` otherwise);
    ``control`` a connected ``softlab.engine.control.ControlClient`` of the live run (its keys then work).
    """
    from softlab.tui.app import SoftlabApp
    from softlab.tui.sources import StoreSource

    source = StoreSource(run_id, store_path, reader=reader, control=control)
    SoftlabApp(source, participant_view=participant_view).run()

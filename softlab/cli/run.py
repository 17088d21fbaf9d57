"""`softlab run PROTOCOL` and `softlab resume RUN`: run (or continue) a protocol, recording every trial.

With a terminal on stdout and without ``--headless`` the live monitor
(softlab.tui) opens; otherwise progress lines go to stderr. The run id (and
nothing else) is printed on stdout; the last line on stderr says how the run
ended, where its results are and the command to run next. Exit codes: 0
the run is done, 1 it failed or was stopped (resume it), 2 bad input.
While it runs, it listens on its control socket (softlab.engine.control), so
``softlab monitor RUN`` and ``softlab control RUN ...`` in another terminal
can drive it.
"""

from __future__ import annotations

import signal
import sys
from pathlib import Path
from typing import Optional

import typer

app = typer.Typer(add_completion=False, no_args_is_help=True)


#: Signals that end a run cleanly (the current attempt cut off, resumable), each recorded as the reason.
STOP_SIGNALS = ("SIGTERM", "SIGHUP")


def _store_arg(handle) -> str:
    import shlex

    return f"--store {shlex.quote(str(handle.store_path))}"


def final_line(handle, status: str, said: set[str] | frozenset = frozenset()) -> str:
    """The run's last line: how it ended, where its results are and what to run next.

    ``said``: messages the progress lines already printed; a failure's reason is not repeated.
    """
    total = len(handle.schedule.trials)
    recorded = len(getattr(handle, "_final", ()) or ())
    where = f"in {handle.store_path} (run {handle.run_id})"
    if status == "done":
        return f"done: {recorded} trials recorded {where} — next: softlab show {handle.run_id} {_store_arg(handle)}"
    shown = handle.reason and any(handle.reason in m or m in handle.reason for m in said if m)
    head = f"{status} ({handle.reason})" if handle.reason and not shown else status
    if status == "stopped":
        nxt = f"continue with: softlab resume {handle.run_id} {_store_arg(handle)}"
    elif status == "failed":  # a failed run (a full disk, a crash of the method) is resumable once fixed
        nxt = (f"see: softlab show {handle.run_id} {_store_arg(handle)}; once the cause is fixed, "
               f"continue with: softlab resume {handle.run_id} {_store_arg(handle)}")
    else:
        nxt = f"see: softlab show {handle.run_id} {_store_arg(handle)}"
    return f"{head}: {recorded} of {total} trials recorded {where} — {nxt}"


def _drive(handle, interactive: bool, printer) -> int:
    """Hand the run to the monitor (or wait headless), stopping cleanly on Ctrl-C / SIGTERM / SIGHUP.

    Each stop is recorded with what caused it: Ctrl-C is the operator, a
    signal is "terminated by signal SIGTERM". The run id alone goes to stdout
    (scripts read it: ``RUN=$(softlab run ... --headless)``); the last line,
    on stderr, says where the results are and what to run next.
    """
    from softlab.states import FINAL_STATES

    def on_signal(signum, frame):  # a clean stop: the current attempt is cut off, resumable
        _stop(handle, f"terminated by signal {signal.Signals(signum).name}")
        if interactive:  # the monitor leaves too: after a hang-up no key can reach it
            from softlab.tui import leave_live

            leave_live()

    server = _control_server(handle)
    old = {}
    for name in STOP_SIGNALS:
        sig = getattr(signal, name, None)
        if sig is None:  # not on this platform
            continue
        try:
            old[sig] = signal.signal(sig, on_signal)
        except ValueError:  # not the main thread
            pass
    try:
        if interactive:
            from softlab.tui import launch_live

            try:
                launch_live(handle)
            except Exception as exc:  # a broken monitor must not leave the run unattended
                sys.stderr.write(f"the monitor failed ({type(exc).__name__}: {exc}); stopping the run\n")
                _stop(handle, f"stopped because the monitor failed ({type(exc).__name__})")
            if handle.state not in FINAL_STATES:
                printer.handle = handle
                handle.bus.subscribe(printer)
        else:
            sys.stdout.write(handle.run_id + "\n")
            sys.stdout.flush()
        while True:
            try:
                status = handle.wait(timeout=0.5)
                if status in FINAL_STATES:
                    break
            except KeyboardInterrupt:
                sys.stderr.write("stopping the run (Ctrl-C again to leave at once)...\n")
                _stop(handle, "stopped by the operator (Ctrl-C)")
                try:
                    status = handle.wait()
                except KeyboardInterrupt:
                    return 130
                break
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
        if server is not None:
            server.close()  # the socket goes with the run
    if status in FINAL_STATES:  # the `show` document, kept with the run: `softlab show` then needs no pandas
        from softlab.analysis.summary import keep

        keep(handle.store_path, handle.run_id)
    if interactive:
        sys.stdout.write(handle.run_id + "\n")
    said = getattr(printer, "said", frozenset()) if not interactive else frozenset()
    sys.stderr.write(final_line(handle, status, said) + "\n")
    return 0 if status == "done" else 1


def _control_server(handle):
    """The run's control socket (softlab.engine.control), for `softlab monitor` / `softlab control` in another
    terminal; a run whose socket cannot be opened goes on without it, saying so."""
    from softlab.engine.control import serve
    from softlab.errors import SoftlabError

    try:
        server = serve(handle)
    except SoftlabError as exc:
        sys.stderr.write(f"warning: no control from a second terminal: {exc}\n")
        return None
    if server.replaced == "stale":
        sys.stderr.write(f"note: replaced a stale control socket {server.entry} (left by a run that crashed)\n")
    return server


def _stop(handle, why: str) -> None:
    """Ask the run to stop. One that ended meanwhile (a signal racing the run's end) has nothing left to
    stop; any other refusal (softlab.states.IllegalRequest) is the CLI's `error: ...`, exit 2."""
    from softlab.states import FINAL_STATES, IllegalRequest

    try:
        handle.stop(why)
    except IllegalRequest:
        if handle.state not in FINAL_STATES:
            raise


def _interactive(headless: bool) -> bool:
    if headless or not sys.stdout.isatty():
        return False
    try:
        import softlab.tui  # noqa: F401
    except ImportError:
        return False
    return True


def _serve_on_lan(loaded) -> None:
    """--lan: set the option ``lan`` of every device that has one (a page for participants, e.g. a touchscreen's)."""
    from softlab.errors import SoftlabError

    opts = getattr(loaded, "device_options", None) or {}
    roles = [role for role, o in opts.items() if "lan" in type(o).model_fields]
    if not roles:
        raise SoftlabError("--lan: no device of this rig serves a page on the LAN",
                           hint="leave --lan out (it applies to devices with a 'lan' option, e.g. a touchscreen)")
    for role in roles:
        opts[role] = opts[role].model_copy(update={"lan": True})


@app.command("run")
def run(
    protocol: Path = typer.Argument(..., help="protocol file (YAML)"),
    backend: Optional[str] = typer.Option(None, "--backend", help="sim or real, for the whole rig"),
    seed: Optional[int] = typer.Option(None, "--seed", help="run seed (default: the protocol's seed)"),
    store: Optional[Path] = typer.Option(None, "--store", help="store file (default $SOFTLAB_STORE or "
                                         "./softlab-store.sqlite)"),
    headless: bool = typer.Option(False, "--headless", help="no monitor: progress lines on stderr"),
    lan: bool = typer.Option(False, "--lan", help="devices that serve a page to participants serve it on the "
                             "LAN (HTTPS, a per-run token), not only on this machine"),
) -> None:
    """Run a protocol on the simulated or real rig, recording every trial."""
    from softlab.engine.progress import ProgressPrinter
    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol

    if backend is not None and backend not in ("sim", "real"):
        from softlab.errors import SoftlabError

        raise SoftlabError(f"unknown backend '{backend}'", hint="use --backend sim or --backend real")
    if seed is not None:
        from softlab.protocol.seeds import check_seed

        seed = check_seed(seed, "--seed")
    loaded = load_protocol(protocol, backend=backend)
    if lan:
        _serve_on_lan(loaded)
    interactive = _interactive(headless)
    printer = ProgressPrinter()
    handle = start_run(loaded, store=store, seed=seed, headless=not interactive,
                       observers=[] if interactive else [printer])
    printer.handle = handle
    raise typer.Exit(_drive(handle, interactive, printer))


@app.command("resume")
def resume(
    run_id: str = typer.Argument(..., metavar="RUN", help="run id (or a unique prefix)"),
    store: Optional[Path] = typer.Option(None, "--store", help="store file"),
    headless: bool = typer.Option(False, "--headless", help="no monitor: progress lines on stderr"),
) -> None:
    """Resume an interrupted run with the same order and seeds."""
    from softlab.engine.progress import ProgressPrinter
    from softlab.engine.runner import resume_run

    interactive = _interactive(headless)
    printer = ProgressPrinter()
    handle = resume_run(run_id, store=store, headless=not interactive, observers=[] if interactive else [printer])
    for notice in handle.notices:  # the record wins over the files on disk: say so where the operator looks
        sys.stderr.write(f"warning: {notice}\n")
    printer.handle = handle
    raise typer.Exit(_drive(handle, interactive, printer))

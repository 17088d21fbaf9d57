"""Starting, resuming and running protocols: the entry points the CLI, the TUI and tests use.

``start_run`` and ``resume_run`` build everything on the caller's thread (so a
bad protocol, an unknown plugin or a device that fails to start is a
SoftlabError raised right there), write the run and its schedule to the
store, and return the :class:`EngineHandle` with the engine running on its
own thread. ``run_protocol`` is the blocking, headless form.
"""

from __future__ import annotations

import secrets
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Iterable

from softlab.engine.engine import Engine
from softlab.errors import SoftlabError

#: The handle the TUI and CLI hold: the engine itself (EngineControl + run_id, store_path, bus, loaded,
#: schedule, state, wait(), pending()).
EngineHandle = Engine


def new_run_id(protocol_name: str) -> str:
    stamp = datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
    return f"{protocol_name}-{stamp}-{secrets.token_hex(3)}"  # 16M ids a second: campaigns start many at once


def _pm(pm: Any):
    if pm is not None:
        return pm
    from softlab.plugins import get_plugin_manager

    return get_plugin_manager()


def _subscribe(engine: Engine, observers: Iterable[Callable[[dict], None]]) -> None:
    for fn in observers:
        engine.bus.subscribe(fn)


def start_run(loaded: Any, *, store: str | Path | None = None, seed: int | None = None, pm: Any = None,
              headless: bool = True, observers: Iterable[Callable[[dict], None]] = (), schedule: Any = None,
              run_id: str | None = None) -> Engine:
    """Start a run of a loaded protocol; returns the handle with the engine running on its own thread.

    ``headless``: nobody answers prompts, verdicts or questionnaires (defaults
    are taken) and operator-gated phases are ready after their minimum.
    ``observers`` are subscribed to the bus before the first document.
    """
    from softlab.store import open_store

    from softlab.protocol.seeds import check_seed

    pm = _pm(pm)
    seed = check_seed(loaded.protocol.seed if seed is None else seed, "seed")
    if schedule is None:
        from softlab.protocol.schedule import expand

        schedule = expand(loaded.protocol, seed)
    from softlab.store.lock import RunLock

    st = open_store(store)
    run_id = run_id or new_run_id(loaded.protocol.name)
    lock = None
    try:
        lock = RunLock(st.path, run_id).acquire()
        engine = Engine(loaded, schedule, st, run_id, seed=seed, pm=pm, headless=headless)
        engine.run_lock = lock
    except BaseException:
        st.close()
        if lock is not None:
            lock.release()
        raise
    _subscribe(engine, observers)
    return _start(engine)


def _start(engine: Engine) -> Engine:
    try:
        return engine.start()
    except BaseException:  # the run never started: leave the rig safe and the store closed
        engine.rig.close()
        engine.store.close()
        if engine.run_lock is not None:
            engine.run_lock.release()
        raise


def resume_clock(rows: list[dict]) -> float:
    """Where a resumed run's clock starts: where the uninterrupted run's clock was at that trial.

    Trials run in index order, so the last attempt in (index, attempt) order
    is the last one that ran. A cut-off attempt (a clean stop's, or one a
    crash left "running") is rerun in its place, so the clock restarts at its
    ``t_start``; otherwise the next trial starts at the last ``t_stop``.
    Starting a cut-off attempt's rerun at its ``t_stop`` instead (as a clean
    stop once did) shifted every later time stamp, and metrics computed from
    them (durations, speeds) then differed in the 12th digit.
    """
    if not rows:
        return 0.0
    last = max(rows, key=lambda r: (r["index"], r["attempt"]))
    if last["status"] == "cutoff" or last["t_stop"] is None:
        return float(last["t_start"] or 0.0)
    return float(last["t_stop"])


def resume_run(run_id: str, *, store: str | Path | None = None, pm: Any = None, headless: bool = True,
               observers: Iterable[Callable[[dict], None]] = ()) -> Engine:
    """Continue a run after a crash or a stop: same order and seeds; cut-off attempts kept and marked."""
    from softlab.api import TrialSpec
    from softlab.protocol.loader import load_protocol
    from softlab.protocol.schedule import Schedule
    from softlab.store import open_store
    from softlab.store.read import read_store

    pm = _pm(pm)
    with read_store(store) as reader:
        run_id = reader.resolve(run_id)
        info = reader.run(run_id)
        reader.check_resumable(run_id, info)  # a damaged record: refused (the store's guard says what is wrong)
        if info["status"] == "done":
            raise SoftlabError(f"run {run_id} is done: nothing to resume",
                               hint=f"softlab show {run_id}")
        path = info["protocol_path"] or f"{info['protocol_name']}.yaml"
        recorded_rig = (info["rig_path"], info["rig_text"]) if info.get("rig_text") is not None else None
        loaded = load_protocol(path, pm=pm, backend=info["backend"], text=info["protocol_text"],
                               rig_file=recorded_rig)
        if loaded.sha256 != info["protocol_hash"]:
            raise SoftlabError(f"run {run_id}: stored protocol text does not match its hash; the store is damaged")
        # the store's compact table as it is (a list of 10^6 TrialSpecs would be a gigabyte)
        stored = info["schedule"]
        trials = getattr(stored, "trials", None) or [TrialSpec.from_dict(d) for d in stored]
        schedule = Schedule(trials, list(info["participants"]), info["codes"], int(info["seed"]))
    from softlab.store.lock import RunLock

    st = open_store(store)
    lock = None
    try:
        lock = RunLock(st.path, run_id).acquire()  # before marking: never cut off a live run's trial
        cut = st.mark_cutoff(run_id)
        with read_store(store) as reader:
            rows = reader.trial_rows(run_id)
            events = [e for e in reader.events(run_id) if e["kind"] in ("questionnaire-answer", "ready")]
        engine = Engine(loaded, schedule, st, run_id, seed=int(info["seed"]), pm=pm, headless=headless,
                        prior=rows, prior_events=events, clock_start=resume_clock(rows))
        engine.run_lock = lock
    except BaseException:
        st.close()
        if lock is not None:
            lock.release()
        raise
    engine.notices = record_notices(info, loaded, pm)
    _subscribe(engine, observers)
    _start(engine)
    engine._post("run-resumed", f"resumed; {cut} cut-off attempt(s) marked", cutoff=cut)
    for notice in engine.notices:
        engine._post("notice", notice)
    return engine


def record_notices(info: dict, loaded: Any, pm: Any) -> list[str]:
    """How the files on disk differ from what the run recorded (resume uses the record, and says so).

    The protocol text and the rig file (path and text) were recorded when the
    run started; a resumed run is rebuilt from them, so an edit to either file
    between a stop and a resume cannot change the rest of the run.
    """
    from softlab.errors import SoftlabError
    from softlab.protocol import yamlsrc
    from softlab.protocol.loader import load_protocol

    out: list[str] = []
    path = info["protocol_path"]
    if path:
        try:
            changed = yamlsrc.read_text(Path(path)) != info["protocol_text"]
        except SoftlabError:
            changed = True
        if changed:
            out.append(f"the protocol file {path} has changed (or is gone) since the run started; resuming with "
                       "the protocol recorded with the run")
    if info.get("rig_text") is None:
        if loaded.rig_path is not None:  # a run recorded before rigs were: the disk's rig is all there is
            out.append(f"the run's record holds no rig (its store predates recorded rigs); using the rig file "
                       f"{loaded.rig_path} as it is now")
        return out
    try:  # what the protocol's rig reference names on disk now
        now = load_protocol(path or f"{info['protocol_name']}.yaml", pm=pm, backend=info["backend"],
                            text=info["protocol_text"])
        changed = now.rig_text != info["rig_text"]
        where = now.rig_path or info["rig_path"]
    except SoftlabError:
        changed, where = True, info["rig_path"]
    if changed:
        out.append(f"the rig file {where} has changed (or no longer loads) since the run started; resuming with "
                   f"the rig recorded with the run ({info['rig_path']})")
    return out


def run_protocol(path: str | Path, *, store: str | Path | None = None, seed: int | None = None,
                 backend: str | None = None, pm: Any = None, progress: bool = False) -> str:
    """Load and run a protocol headless, blocking until it ends; returns the run id.

    Raises RunFailed (exit code 1) when the run does not finish as "done".
    """
    from softlab.errors import RunFailed
    from softlab.protocol.loader import load_protocol

    pm = _pm(pm)
    loaded = load_protocol(path, pm=pm, backend=backend)
    observers = []
    if progress:
        from softlab.engine.progress import ProgressPrinter

        observers.append(ProgressPrinter())
    handle = start_run(loaded, store=store, seed=seed, pm=pm, headless=True, observers=observers)
    status = handle.wait()
    if status != "done":
        raise RunFailed(f"run {handle.run_id} ended {status}: {handle.reason}",
                        hint=f"softlab resume {handle.run_id}" if status == "stopped" else None)
    return handle.run_id

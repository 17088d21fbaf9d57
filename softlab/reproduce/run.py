"""Running the chapters' protocols for ``softlab reproduce``: reuse, resume or start each run, through an executor.

A job is one protocol of one chapter (overrides of ``--quick`` applied). A
run is the same run when its protocol text (hash) and seed are the same, so
before anything starts each job looks in the store: a done run is reused, an
unfinished one (stopped, or left ``running`` by a kill) is resumed with
``softlab resume``'s machinery (same order and seeds, its cut-off attempt
kept and marked), and only a job with no run starts one. Interrupting
``softlab reproduce`` and running it again therefore continues where it
stopped and re-runs no finished trial.

Jobs go to a campaign executor (softlab.engine.campaign): ``process``
(default), ``thread``, ``inprocess`` or ``dask``. Each worker prints one
progress line per trial on stderr, prefixed with its chapter and protocol;
the caller prints one line per protocol as it ends. An executor whose workers
share no disk (dask) runs a job whole and returns its documents: it reuses
done runs but cannot resume a partial one (there never is one: the caller
records a run whole or not at all).
"""

from __future__ import annotations

import sys
import threading
from concurrent.futures import as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from softlab.errors import SoftlabError

#: engines started in this process by reproduce jobs: a Ctrl-C in the caller stops them (thread executors)
_LIVE: set = set()
_LIVE_LOCK = threading.Lock()


@dataclass
class Job:
    """One protocol of one chapter to run (picklable: process pools carry it to a worker)."""

    chapter: int
    key: str
    protocol: str  # the file's path
    seed: int
    overrides: dict = field(default_factory=dict)
    store: str | None = None
    resume: str | None = None  # an unfinished run to continue
    label: str = ""
    caller_pid: int = 0  # the reproduce process: a worker whose parent is gone stops its run (resumable)


@dataclass
class Outcome:
    """What became of one protocol: its run, and how (reused, resumed, ran, not built, failed)."""

    chapter: int
    key: str
    file: str
    how: str
    run_id: str | None = None
    status: str | None = None
    message: str = ""


class _Lines:
    """A progress printer's output, each line prefixed with the job's label."""

    def __init__(self, label: str, stream: Any):
        self.label, self.stream = label, stream

    def write(self, text: str) -> int:
        for line in text.splitlines():
            if line.strip():
                self.stream.write(f"{self.label}: {line}\n")
        return len(text)

    def flush(self) -> None:
        self.stream.flush()


def run_reproduce_job(job: Job, quiet: bool = False) -> tuple[str, str]:
    """Resume or start the job's run and wait for its end; returns (run id, status). Top-level for pickling.

    A KeyboardInterrupt (Ctrl-C reaches the workers too) stops the run
    cleanly, so the next ``softlab reproduce`` resumes it.
    """
    from softlab.engine.progress import ProgressPrinter
    from softlab.engine.runner import resume_run, start_run

    observers = [] if quiet else [ProgressPrinter(_Lines(job.label, sys.stderr))]
    if job.resume:
        handle = resume_run(job.resume, store=job.store, headless=True, observers=observers)
    else:
        loaded = load_job(job)
        handle = start_run(loaded, store=job.store, seed=job.seed, headless=True, observers=observers)
    with _LIVE_LOCK:
        _LIVE.add(handle)
    _watch_caller(job, handle)
    old = _term_interrupts(job)
    try:
        try:
            status = handle.wait()
        except KeyboardInterrupt:
            handle.stop("interrupted: softlab reproduce resumes it")
            handle.wait()
            raise
    finally:
        with _LIVE_LOCK:
            _LIVE.discard(handle)
        if old is not None:
            import signal

            signal.signal(signal.SIGTERM, old)
    return handle.run_id, status


def _term_interrupts(job: Job) -> Any:
    """In a worker process's main thread: SIGTERM interrupts the wait (the caller's Ctrl-C); returns the old handler."""
    import os
    import signal

    if not job.caller_pid or job.caller_pid == os.getpid() or threading.current_thread() is not threading.main_thread():
        return None

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    return signal.signal(signal.SIGTERM, interrupt)


def _watch_caller(job: Job, handle: Any) -> None:
    """In a worker process: stop the run when the caller dies (kill -9), so no orphan keeps the run's lock."""
    import os

    if not job.caller_pid or job.caller_pid == os.getpid() or os.getppid() != job.caller_pid:
        return

    from softlab.states import FINAL_STATES

    def watch() -> None:
        while handle.wait(0.5) not in FINAL_STATES:
            if os.getppid() != job.caller_pid:
                handle.stop("softlab reproduce ended (killed?): softlab reproduce resumes it")
                return

    threading.Thread(target=watch, name="reproduce-caller-watch", daemon=True).start()


def stop_live(reason: str) -> int:
    """Stop every reproduce run this process drives (thread and in-process executors); returns how many."""
    with _LIVE_LOCK:
        live = list(_LIVE)
    for h in live:
        try:
            h.stop(reason)
        except Exception:  # already ended
            pass
    return len(live)


def load_job(job: Job):
    """The job's protocol loaded and validated with its overrides (ProtocolError on bad input)."""
    from softlab.engine.campaign import CampaignJob, prepare

    return prepare(CampaignJob(Path(job.protocol), overrides=dict(job.overrides)))


def find_run(reader: Any, loaded: Any, seed: int) -> dict | None:
    """The latest stored run of this protocol text and seed (None when there is none)."""
    best = None
    for r in reader.runs():
        if r.get("protocol_name") != loaded.protocol.name or r.get("seed") != seed:
            continue
        try:
            info = reader.run(r["id"], schedule=False)
        except SoftlabError:  # a damaged record is not reused; a new run is made
            continue
        if info.get("protocol_hash") == loaded.sha256 and info.get("backend") == "sim":
            best = r
    return best


def plan_jobs(chapters: list, protocols_dir: Path, store: str | None, quick: bool,
              extra_dirs: list[Path] = ()) -> tuple[list[Job], list[Outcome], dict[tuple, Outcome]]:
    """Jobs to run and outcomes known already (not built, reused), keyed by (chapter, protocol key).

    A protocol file found in no folder is "not built"; one that does not
    validate (with its quick overrides) is "invalid", with the error's first line.
    """
    import contextlib
    import os

    from softlab.store.read import read_store, store_path

    jobs: list[Job] = []
    known: dict[tuple, Outcome] = {}
    order: list[Outcome] = []
    exists = store_path(store).is_file()
    with (read_store(store) if exists else contextlib.nullcontext()) as reader:
        for ch in chapters:
            for key, entry in ch.data.protocols.items():
                path = next((d / entry.file for d in [protocols_dir, *extra_dirs] if (d / entry.file).is_file()),
                            None)
                out = Outcome(ch.number, key, entry.file, "not built")
                order.append(out)
                known[(ch.number, key)] = out
                if path is None:
                    out.message = f"{entry.file} is not in {protocols_dir}: not built yet"
                    continue
                job = Job(ch.number, key, str(path), 0, dict(entry.quick) if quick else {}, store,
                          label=f"ch{ch.number} {key}", caller_pid=os.getpid())
                try:
                    loaded = load_job(job)
                except SoftlabError as exc:  # reported in its row and the runs table; the other chapters go on
                    out.how, out.message = "invalid", str(exc).splitlines()[0]
                    continue
                job.seed = entry.seed if entry.seed is not None else int(loaded.protocol.seed or 0)
                found = find_run(reader, loaded, job.seed) if reader is not None else None
                if found is not None and found["status"] == "done":
                    out.how, out.run_id, out.status = "reused", found["id"], "done"
                    continue
                if found is not None:
                    job.resume = found["id"]
                out.how = "to resume" if job.resume else "to run"
                jobs.append(job)
    return jobs, order, known


def run_jobs(jobs: list[Job], known: dict[tuple, Outcome], executor: str = "process", max_workers: int | None = None,
             pm: Any = None, say: Callable[[str], None] | None = None, quiet: bool = False) -> None:
    """Run the jobs through the executor, filling their outcomes; a Ctrl-C stops them resumably and re-raises.

    Worker processes are started with SIGINT ignored, so a terminal's Ctrl-C
    reaches this process only; it then asks each worker to stop its run
    (SIGTERM, which a running job turns into a clean stop) and waits for them.
    """
    from softlab.engine.campaign import CampaignJob, _source, get_executor, record_documents, run_job_documents

    say = say or (lambda s: None)
    if not jobs:
        return
    ex = get_executor(executor, max_workers, pm)
    on_client = getattr(ex, "stores_on_client", False)
    total = len(jobs)
    done = 0
    try:
        futures = {}
        with _sigint_ignored():  # a process pool spawns its workers while jobs are submitted
            for job in jobs:
                if on_client:  # the whole run on a worker; the caller records it
                    cj = CampaignJob(Path(job.protocol), seed=job.seed, overrides=dict(job.overrides))
                    futures[ex.submit(run_job_documents, cj, _source(cj)[0])] = job
                else:
                    futures[ex.submit(run_reproduce_job, job, quiet)] = job
        for fut in as_completed(futures):
            job = futures[fut]
            out = known[(job.chapter, job.key)]
            done += 1
            try:
                if on_client:
                    run_id, docs = fut.result()
                    record_documents(docs, job.store)
                    status = next((d.get("status") for d in reversed(docs) if d["type"] == "run-stop"), "done")
                else:
                    run_id, status = fut.result()
                out.how = "resumed" if job.resume and not on_client else "ran"
                out.run_id, out.status = run_id, status
            except Exception as exc:
                out.how, out.message = "failed", f"{type(exc).__name__}: {exc}"
            say(f"[{done}/{total}] ch{job.chapter} {job.key}: {out.how}"
                + (f" {out.run_id} ({out.status})" if out.run_id else "")
                + (f": {out.message}" if out.message else ""))
    except KeyboardInterrupt:
        stop_live("interrupted (Ctrl-C): softlab reproduce resumes it")
        _stop_workers(ex)
        ex.shutdown(wait=True, cancel_futures=True)
        raise
    ex.shutdown(wait=True)


class _sigint_ignored:
    """SIGINT ignored for a while (in the main thread only): processes spawned meanwhile inherit it."""

    def __enter__(self):
        import signal

        self.old = None
        if threading.current_thread() is threading.main_thread():
            self.old = signal.signal(signal.SIGINT, signal.SIG_IGN)
        return self

    def __exit__(self, *exc):
        import signal

        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)
        return False


def _stop_workers(ex: Any) -> None:
    """Ask a process pool's workers to stop their runs: SIGTERM (a running job stops its run cleanly)."""
    import os
    import signal

    for p in list((getattr(ex, "_processes", None) or {}).values()):
        try:
            os.kill(p.pid, signal.SIGTERM)
        except (OSError, AttributeError):
            pass

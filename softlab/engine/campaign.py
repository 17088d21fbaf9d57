"""Campaigns: many runs (parameter sweeps, many virtual participants, many seeds) through an executor.

A :class:`CampaignJob` names a protocol (a path or YAML text), a seed, a store
and option overrides as dotted keys (``{"participants.count": 20,
"method.options.effect": 0.3, "phases.0.repetitions": 5}``). Every job is
loaded and validated in the calling process first, so a bad override is a
SoftlabError before any run starts. Then the jobs go to an executor: any
``concurrent.futures.Executor`` factory registered through the
``register_executors`` hook (built-ins in ``softlab_plugins.executors``:
``inprocess`` — one after the other in this process, ``thread``, and
``process`` — a spawn-context process pool).

An executor whose workers share no disk with the caller (``stores_on_client``,
e.g. ``dask``) gets :func:`run_job_documents` instead: the worker runs the job
into a scratch store and returns every document; the caller, the one writer,
records them (:func:`record_documents`), so a run is in the store whole or
not at all.

Stores: a job's ``store`` if it has one, else the campaign's ``store``
argument, else the default store. Many jobs may share one file: SQLite in
WAL mode serialises writers, each with a 30 s busy timeout, and every
transaction the engine makes is short (one trial, one flush).
"""

from __future__ import annotations

import functools
from concurrent.futures import as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from softlab.errors import Location, Problem, ProtocolError, SoftlabError


@dataclass
class CampaignJob:
    """One run of a campaign."""

    protocol: str | Path  # a protocol file, or the YAML text itself
    seed: int | None = None
    store: str | Path | None = None
    overrides: dict[str, Any] = field(default_factory=dict)
    backend: str | None = None
    label: str = ""


class CampaignError(SoftlabError):
    """Some jobs of a campaign failed; ``run_ids`` holds what the others produced (None where failed)."""

    exit_code = 1

    def __init__(self, message: str, run_ids: list[str | None], errors: dict[int, str]):
        super().__init__(message)
        self.run_ids = run_ids
        self.errors = errors


def _source(job: CampaignJob) -> tuple[str, Path | None]:
    p = job.protocol
    if isinstance(p, Path) or ("\n" not in str(p) and Path(str(p)).exists()):
        from softlab.protocol import yamlsrc

        return yamlsrc.read_text(Path(p)), Path(p)
    return str(p), None


def apply_overrides(text: str, overrides: dict[str, Any], file: str | None = None) -> str:
    """The protocol text with dotted-key overrides applied (lists indexed by number)."""
    if not overrides:
        return text
    import yaml

    data = yaml.safe_load(text)
    for key, value in overrides.items():
        parts = str(key).split(".")
        node = data
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            if isinstance(node, list):
                try:
                    idx = int(part)
                    node[idx]
                except (ValueError, IndexError):
                    raise ProtocolError([Problem(f"override '{key}': '{part}' is not an index of a list of "
                                                 f"{len(node)}", Location(file, path=tuple(parts[:i])))]) from None
                if last:
                    node[idx] = value
                else:
                    node = node[idx]
            elif isinstance(node, dict):
                if last:
                    node[part] = value
                else:
                    node = node.setdefault(part, {})
            else:
                raise ProtocolError([Problem(f"override '{key}': '{'.'.join(parts[:i])}' is not a mapping",
                                             Location(file, path=tuple(parts[:i])))])
    return yaml.safe_dump(data, sort_keys=False)


def prepare(job: CampaignJob, pm: Any = None):
    """Load and validate one job (overrides applied); raises ProtocolError."""
    from softlab.protocol.loader import load_protocol

    if job.seed is not None:
        from softlab.protocol.seeds import check_seed

        check_seed(job.seed, "the job's seed")
    text, path = _source(job)
    text = apply_overrides(text, job.overrides, str(path) if path else None)
    return load_protocol(path, pm=pm, backend=job.backend, text=text)


def run_job(job: CampaignJob, store: str | Path | None = None, pm: Any = None) -> str:
    """Run one job to its end (headless); returns its run id. Top-level so process pools can pickle it."""
    from softlab.engine.runner import start_run

    loaded = prepare(job, pm)
    handle = start_run(loaded, store=job.store or store, seed=job.seed, pm=pm, headless=True)
    handle.wait()
    return handle.run_id


def run_job_documents(job: CampaignJob, text: str) -> tuple[str, list[dict]]:
    """Run one job on a worker that shares no disk with the caller; returns (run id, every document, in order).

    ``text`` is the protocol as the caller read it, used where the job's path
    does not exist on the worker. The run goes to a scratch store deleted
    afterwards; what is kept is what the bus saw, which is what the store got.
    """
    import dataclasses
    import tempfile

    from softlab.engine.runner import start_run

    p = job.protocol
    a_path = isinstance(p, Path) or "\n" not in str(p)
    if not (a_path and Path(str(p)).exists()):
        job = dataclasses.replace(job, protocol=text)
    loaded = prepare(job)
    docs: list[dict] = []

    def keep(d: dict) -> None:
        if d["type"] == "run-start":  # the schedule is a lazy view of the engine's: a list travels
            d = {**d, "schedule": list(d["schedule"])}
        docs.append(d)

    with tempfile.TemporaryDirectory(prefix="softlab-job-") as tmp:
        handle = start_run(loaded, store=Path(tmp) / "job.sqlite", seed=job.seed, headless=True, observers=[keep])
        handle.wait()
    if handle.bus.errors:  # a dropped observer would return a run with documents missing
        raise RuntimeError(f"run {handle.run_id}: documents not collected: {handle.bus.errors[0]}")
    return handle.run_id, docs


def record_documents(docs: list[dict], store: str | Path | None = None) -> None:
    """Write a run's documents (from :func:`run_job_documents`) into the store, as its engine would have."""
    from softlab.store import open_store

    st = open_store(store)
    try:
        for d in docs:
            st.write(d)
    finally:
        st.close()


def get_executor(name: str, max_workers: int | None = None, pm: Any = None, options: dict | None = None):
    """The executor ``name`` (``options``: keyword arguments of its ``create``, e.g. dask's ``address``)."""
    if pm is None:
        from softlab.plugins import get_plugin_manager

        pm = get_plugin_manager()
    cls = pm.get("executor", name).cls
    return cls.create(max_workers, **(options or {}))


def run_campaign(jobs: list[CampaignJob], executor: str = "process", max_workers: int | None = None,
                 progress: Callable[[int, int, CampaignJob, Any], None] | None = None, *,
                 store: str | Path | None = None, pm: Any = None,
                 executor_options: dict | None = None) -> list[str]:
    """Run every job; returns the run ids in job order. Raises CampaignError if any job failed."""
    if pm is None:
        from softlab.plugins import get_plugin_manager

        pm = get_plugin_manager()
    for job in jobs:  # every job valid before any starts
        prepare(job, pm)
    ex = get_executor(executor, max_workers, pm, executor_options)
    in_process = getattr(ex, "shares_memory", False)
    on_client = getattr(ex, "stores_on_client", False)
    # a process pool's workers load their own plugin manager (same environment); in-process ones share ours
    fn = functools.partial(run_job, store=store, pm=pm if in_process else None)
    results: list[str | None] = [None] * len(jobs)
    errors: dict[int, str] = {}
    with ex:
        if on_client:
            futures = {ex.submit(run_job_documents, job, _source(job)[0]): i for i, job in enumerate(jobs)}
        else:
            futures = {ex.submit(fn, job): i for i, job in enumerate(jobs)}
        done = 0
        for fut in as_completed(futures):
            i = futures[fut]
            done += 1
            try:
                if on_client:
                    run_id, docs = fut.result()
                    record_documents(docs, jobs[i].store or store)
                    results[i] = run_id
                else:
                    results[i] = fut.result()
                outcome: Any = results[i]
            except Exception as exc:
                errors[i] = f"{type(exc).__name__}: {exc}"
                outcome = exc
            if progress is not None:
                progress(done, len(jobs), jobs[i], outcome)
    if errors:
        raise CampaignError(f"{len(errors)} of {len(jobs)} campaign jobs failed: "
                            + "; ".join(f"job {i}: {e}" for i, e in sorted(errors.items())[:5]), results, errors)
    return [r for r in results if r is not None]

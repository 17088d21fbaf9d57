"""Every hook softlab calls, with when it fires and what it returns.

softlab uses registries, not return values (as datasette and llm do): a
`register_*` hook receives a `register(cls)` callable, and the plugin calls it
once per class it provides. One hook per kind keeps `softlab plugins` able to
say what kind each class is without guessing. Hook arguments only grow;
implementations take the arguments they use (pluggy passes by name).

A registered class carries:

- ``name``: unique within its kind (lower_snake_case);
- ``summary``: one line for ``softlab plugins``;
- ``Options``: a nested pydantic model (``extra="forbid"``) whose fields have
  descriptions; a protocol's ``options:`` for that plugin are validated by it.

Each hook's docstring says, as pytest's hookspecs do, what each argument is,
when the hook fires and what it may return. No hook is ``firstresult``: every
implementation is called, one by one, and one that raises is reported against
its plugin (a register hook: in ``softlab plugins``; validate_protocol: as a
problem; an observer: as an ``error`` event of the run) while the others go
on. docs/plugins.md has a section and an example for every hook; a test fails
when one is missing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable

import pluggy

if TYPE_CHECKING:  # the real types, for readers and type checkers; never imported at run time
    from pathlib import Path

    from softlab.api import TrialResult, TrialSpec
    from softlab.engine.engine import RunInfo
    from softlab.errors import Problem
    from softlab.protocol.schema import Protocol, Rig
    from softlab.report import ReportRun, Section

PROJECT = "softlab"

hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)

#: ``register(cls)``: add one class to the hook's registry (its ``name`` unique within the kind)
Register = Callable[[type], None]

_REGISTER_DOC = """

    :param register: call ``register(cls)`` once per class; a duplicate name (naming both plugins) or a
        class without a string ``name`` is a plugin error.

    Fires once, when the registries are first built (the first ``softlab`` command that needs a
    plugin), not at import; while softlab's discovery cache matches the installation, a command lists
    the classes from the cache and the hook does not fire (softlab.plugin_cache). Returns nothing.
    """


def _register_spec(fn):
    fn.__doc__ = (fn.__doc__ or "").rstrip() + _REGISTER_DOC
    return hookspec(fn)


@_register_spec
def register_hands(register: Register) -> None:
    """Register hand device classes (soft hands, human-hand models): ``DevicePlugin`` subclasses of kind hand."""


@_register_spec
def register_grippers(register: Register) -> None:
    """Register gripper device classes (jaw grippers, the Mag-Gripper)."""


@_register_spec
def register_arms(register: Register) -> None:
    """Register arm device classes (velocity-controlled manipulators)."""


@_register_spec
def register_sensors(register: Register) -> None:
    """Register sensor device classes (force/torque, touchscreen, motion capture)."""


@_register_spec
def register_worlds(register: Register) -> None:
    """Register simulated worlds (``softlab.api.World``): the physics a rig's ``sim`` devices share."""


@_register_spec
def register_methods(register: Register) -> None:
    """Register methods (``softlab.api.Method``): what a trial does, ``run_trial(ctx) -> TrialResult``."""


@_register_spec
def register_criteria(register: Register) -> None:
    """Register success criteria (``Criterion``), evaluated on a trial's result and recorded streams."""


@_register_spec
def register_metrics(register: Register) -> None:
    """Register metrics (``Metric``), evaluated on a trial's result and recorded streams after the trial."""


@_register_spec
def register_executors(register: Register) -> None:
    """Register campaign executors: classes whose ``create(max_workers)`` returns a ``concurrent.futures.Executor``."""


@hookspec
def validate_protocol(protocol: Protocol) -> list[Problem] | None:
    """Check a loaded protocol beyond its schema.

    :param protocol: the validated ``softlab.protocol.schema.Protocol`` (rig resolved).

    Fires in ``softlab validate``, ``plan`` and before every run, after the schema and the
    plugins' Options models have accepted the protocol. Return a list of
    ``softlab.errors.Problem`` (empty or None when all is well); a problem's ``where.path`` is
    the key path inside the protocol and the loader fills in line and column. Check only
    protocols of your own plugins (look at ``protocol.method.plugin``).
    """


@hookspec
def doctor_checks(rig: Rig | None) -> list[dict] | None:
    """Extra environment checks for ``softlab doctor`` (a driver, a licence, a calibration file...).

    :param rig: the ``--rig`` file's ``softlab.protocol.schema.Rig``, or None without one.

    Fires once per ``softlab doctor``. Return a list of dicts ``{"name": str, "status": "ok" |
    "warn" | "fail", "detail": str, "fix": str}`` (``fix``: what the user should do, for a
    failure). Keep each check quick: a network probe with a short timeout at most. A hook that
    raises is reported as a failed check, not a crash.
    """


@hookspec
def run_started(run: RunInfo) -> None:
    """Observe a run's start.

    :param run: the engine's ``RunInfo`` (run id, protocol, schedule, seed, store path).

    Fires after the run's schedule is stored and before its first trial (also when a run is
    resumed). ``run.schedule.trials`` is a read-only Sequence of ``TrialSpec`` computed on
    demand (softlab.protocol.trials): index it, iterate it or take its ``cell_summary()``;
    copying it into a list costs about a kilobyte a trial. Returns nothing.
    """


@hookspec
def trial_finished(run: RunInfo, trial: TrialSpec, result: TrialResult) -> None:
    """Observe a finished trial.

    :param run: the engine's ``RunInfo``.
    :param trial: the trial's ``TrialSpec`` (index, phase, participant, levels, seed).
    :param result: its ``TrialResult`` after the criterion and the metric plugins (success,
        outcome, metrics).

    Fires after the trial's result is committed to the store, for every attempt that ends.
    Returns nothing; keep it quick (it runs on the engine's thread, between trials).
    """


@hookspec
def run_finished(run: RunInfo) -> None:
    """Observe a run's end.

    :param run: the engine's ``RunInfo``.

    Fires once when a run ends (done, stopped, aborted or failed), after its last record is
    committed. Returns nothing.
    """


@hookspec
def report_sections(run: ReportRun) -> list[Section] | None:
    """Add sections to ``softlab report`` for a run: tables as rows, figures with alt text, short text.

    :param run: a ``softlab.report.ReportRun``: the run's id, status, store record (``info``), validated
        ``protocol``, ``method`` (the method plugin's name), ``trials`` DataFrame, ``show`` (the
        ``softlab show --json`` document) and ``stream(name, index)`` to read recorded samples.

    Fires once per run of a ``softlab report``, after the core's sections (provenance, success,
    metrics, questionnaires) are built. Return a list of ``softlab.report.Section`` (or None) for
    runs of your own method only (look at ``run.method``); figures are ``softlab.report.Figure``
    with a matplotlib figure or PNG bytes and an ``alt`` text. When no plugin returns a section
    for a run, the report shows its method's ``summarize`` tables instead. A hook that raises
    becomes a section naming the plugin and the error; the report goes on.
    """


@hookspec
def thesis_results() -> list[str | Path] | None:
    """Give ``softlab reproduce`` the thesis data files this plugin ships (one per chapter).

    Fires once per ``softlab reproduce`` invocation, when it collects the chapters, before any
    run starts. Return the paths of YAML data files (softlab.reproduce describes the format):
    a chapter's number and title, its protocols (file names, looked up in the protocols folder,
    with the overrides of ``--quick``) and its results (the thesis's number with its section or
    table, where softlab's number is in ``softlab show --json``, a band, a docs anchor). Two
    files with the same chapter number, or a path that is not a file, stop the command with an
    error naming both plugins; the core never knows a chapter on its own.
    """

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
"""

from __future__ import annotations

from typing import Any, Callable

import pluggy

PROJECT = "softlab"

hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)

Register = Callable[[type], None]


@hookspec
def register_hands(register: Register) -> None:
    """Register hand device classes (soft hands, human-hand models). Called once at plugin load."""


@hookspec
def register_grippers(register: Register) -> None:
    """Register gripper device classes (jaw grippers, Mag-Gripper). Called once at plugin load."""


@hookspec
def register_arms(register: Register) -> None:
    """Register arm device classes (velocity-controlled manipulators). Called once at plugin load."""


@hookspec
def register_sensors(register: Register) -> None:
    """Register sensor device classes (force/torque, touchscreen, motion capture). Called once at plugin load."""


@hookspec
def register_worlds(register: Register) -> None:
    """Register simulated worlds: the physics that a rig's `sim` devices share. Called once at plugin load."""


@hookspec
def register_methods(register: Register) -> None:
    """Register methods: what a trial does (``run_trial(ctx) -> TrialResult``). Called once at plugin load."""


@hookspec
def register_criteria(register: Register) -> None:
    """Register success criteria, evaluated on a trial's result and recorded streams."""


@hookspec
def register_metrics(register: Register) -> None:
    """Register metrics, evaluated on a trial's result and recorded streams after the trial."""


@hookspec
def register_executors(register: Register) -> None:
    """Register campaign executors (factories of ``concurrent.futures.Executor``)."""


@hookspec
def validate_protocol(protocol: Any) -> list | None:
    """Check a loaded protocol beyond its schema.

    Called by ``softlab validate`` and before every run, after the schema and
    the plugins' Options models have accepted it. Return a list of
    ``softlab.errors.Problem`` (empty or None when all is well); the location's
    ``path`` is the key path inside the protocol, the loader fills in line and
    column.
    """


@hookspec
def doctor_checks(rig: Any) -> list | None:
    """Extra environment checks for ``softlab doctor`` (a driver, a licence, a calibration file...).

    ``rig`` is the ``--rig`` file's Rig (None without one). Return a list of
    dicts ``{"name": str, "status": "ok" | "warn" | "fail", "detail": str,
    "fix": str}`` (``fix``: what the user should do, for a failure). Keep each
    check quick: a network probe with a short timeout at most. A hook that
    raises is reported as a failed check, not a crash.
    """


@hookspec
def run_started(run: Any) -> None:
    """Fires after a run's schedule is stored and before its first trial. ``run`` is the engine's RunInfo.

    ``run.schedule.trials`` is a read-only Sequence of TrialSpec computed on demand
    (softlab.protocol.trials): index it, iterate it or take its ``cell_summary()``;
    copying it into a list costs about a kilobyte a trial.
    """


@hookspec
def trial_finished(run: Any, trial: Any, result: Any) -> None:
    """Fires after a trial's result is committed to the store."""


@hookspec
def run_finished(run: Any) -> None:
    """Fires once when a run ends (done, stopped or aborted), after its last record is committed."""

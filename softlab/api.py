"""The contracts between the engine and plugins: trials, participants, results, contexts and base classes.

Methods, worlds, criteria and metrics subclass the bases here; the engine
hands a method a :class:`TrialContext` and gets a :class:`TrialResult` back.
Methods never write to the store: they call ``ctx.record`` and the engine
turns that into documents.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar, Iterable, Mapping

from pydantic import BaseModel, ConfigDict

from softlab.states import RunState


class NoOptions(BaseModel):
    """No options."""

    model_config = ConfigDict(extra="forbid")


class TrialAborted(Exception):
    """Raised inside a trial when the operator aborts it (or stops the run)."""


class EmergencyStop(Exception):
    """Raised inside a trial after an emergency stop put the rig in its safe state."""


@dataclass(frozen=True)
class TrialSpec:
    """One scheduled trial: fixed before the run starts, written to the store with the schedule."""

    index: int  # position in the run's schedule, 0-based
    phase: str
    participant: str  # pseudonymous id
    levels: Mapping[str, Any]  # variable -> level (names, operator-facing)
    codes: Mapping[str, str]  # variable -> participant-facing code (blinded variables only)
    seed: int
    repetition: int = 0  # repetition of this cell within the phase for this participant
    optional: bool = False  # beyond a gated phase's minimum: skipped once the gate opens
    participant_index: int = 0

    def to_dict(self) -> dict:
        return {
            "index": self.index,
            "phase": self.phase,
            "participant": self.participant,
            "levels": dict(self.levels),
            "codes": dict(self.codes),
            "seed": self.seed,
            "repetition": self.repetition,
            "optional": self.optional,
            "participant_index": self.participant_index,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "TrialSpec":
        return cls(**{k: d[k] for k in cls.__dataclass_fields__ if k in d})

    @property
    def cell(self) -> str:
        return ",".join(f"{k}={v}" for k, v in sorted(self.levels.items()))


@dataclass(frozen=True)
class ParticipantState:
    """What a method may know of a participant: a pure function of their seed and completed trials.

    ``completed`` holds the trials this participant finished before this one
    (cut-off attempts excluded unless the phase says they count as practice),
    in order, so a resumed run sees exactly what an uninterrupted one would.
    """

    id: str
    kind: str  # "virtual" or "human"
    seed: int
    model: Mapping[str, Any]  # the protocol's virtual-participant model options
    completed: tuple[TrialSpec, ...] = ()

    def practice(self, **levels: Any) -> int:
        """How many completed trials match the given levels (all trials when none given)."""
        return sum(1 for t in self.completed if all(t.levels.get(k) == v for k, v in levels.items()))


@dataclass
class TrialResult:
    """What a trial produced. ``success`` None means the operator (or a criterion) decides."""

    success: bool | None = None
    outcome: str = ""
    metrics: dict[str, float] = field(default_factory=dict)
    notes: str = ""
    data: dict[str, Any] = field(default_factory=dict)  # small JSON-able extras (per-trial tables)


@dataclass(frozen=True)
class Tick:
    """One control-loop cycle."""

    index: int
    t: float  # clock time at the start of the cycle (s)
    dt: float  # nominal period (s)


@dataclass
class LoopStats:
    """Statistics of a finished control loop."""

    ticks: int = 0
    missed_deadlines: int = 0
    max_lateness: float = 0.0
    faults: int = 0
    stopped_by: str = ""  # "step", "duration", "max_ticks", "fault", "abort", "watchdog"


class TrialContext:
    """What a method gets for one trial. The engine provides the implementation.

    Attributes: ``trial`` (TrialSpec), ``participant`` (ParticipantState),
    ``devices`` (role -> device, already behind the core's limits), ``world``
    (the simulated world, None on real rigs), ``clock``, ``rng`` (numpy
    Generator seeded from the trial's seed), ``options`` (the method's
    validated Options), ``protocol`` (the validated Protocol), ``attempt``
    (0 for the first try, 1.. for retries after a fault).
    """

    trial: TrialSpec
    participant: ParticipantState
    devices: Mapping[str, Any]
    world: Any
    clock: Any
    rng: Any
    options: Any
    protocol: Any
    attempt: int

    def record(self, stream: str, samples: Any, t: Any = None) -> None:
        """Record samples of a stream: a 2-D array (rows × columns) or a dict of equal-length columns.

        ``t`` gives the rows' times (s, from the clock); when omitted, the
        clock's current time is used for a single row.
        """
        raise NotImplementedError

    def control_loop(
        self,
        step: Callable[[Tick], Any],
        rate_hz: float,
        duration: float | None = None,
        max_ticks: int | None = None,
        on_fault: Callable[[Exception], None] | None = None,
        batch: Callable[[Tick, float], int] | None = None,
    ) -> LoopStats:
        """Drive ``step(tick)`` at a fixed rate until it returns False, or duration / max_ticks pass.

        In simulation each tick is followed by one world step of 1/rate_hz;
        on a real rig a timing thread measures deadlines and a watchdog puts
        the rig in its safe state on repeated misses or a device fault.
        ``batch`` (simulation only, ignored on a real rig): ``batch(tick,
        n_left)`` runs whole cycles itself, world steps included, and returns
        how many (0: the loop runs ``step``); see softlab.hardware.loops.
        """
        raise NotImplementedError

    def state(self, name: str) -> None:
        """Tell the operator which state of the method's state machine the trial is in."""
        raise NotImplementedError

    def event(self, kind: str, message: str = "", **data: Any) -> None:
        """Record an event (shown in the TUI's log, stored with the trial)."""
        raise NotImplementedError

    def ask(self, prompt: str, choices: list[str] | None = None, default: str | None = None) -> str:
        """Ask the operator; blocks until answered. Headless runs return ``default`` (or the first choice)."""
        raise NotImplementedError

    def checkpoint(self) -> None:
        """Honour pause and abort: blocks while paused, raises TrialAborted when aborted."""
        raise NotImplementedError


class PluginBase:
    """Common class attributes of registered classes."""

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    Options: ClassVar[type[BaseModel]] = NoOptions

    def __init__(self, options: BaseModel | None = None):
        self.options = options if options is not None else self.Options()


class Method(PluginBase):
    """What trials do. ``roles`` names the rig roles the method needs (role -> device Protocol name)."""

    roles: ClassVar[Mapping[str, str]] = {}

    def setup(self, run: Any) -> None:
        """Called once per run (and once after resume) before the first trial."""

    def run_trial(self, ctx: TrialContext) -> TrialResult:
        raise NotImplementedError

    def teardown(self) -> None:
        """Called once when the run ends, whatever the reason."""

    def summarize(self, trials: Any, protocol: Any) -> dict:
        """Method-specific tables for ``softlab show`` from the trials DataFrame (optional)."""
        return {}

    @classmethod
    def metric_names(cls, options: Any) -> Iterable[str] | None:
        """The names of the metrics ``run_trial`` may put in ``TrialResult.metrics`` with these options.

        ``validate`` checks a criterion's metric against them (a threshold on a
        misspelt metric failed every trial silently). None: not declared, no check.
        """
        return None


class World(PluginBase):
    """A simulated world: the physics a rig's sim devices share. Stepped by the virtual clock."""

    def __init__(self, options: BaseModel | None = None, seed: int = 0):
        super().__init__(options)
        self.seed = seed

    def reset(self, trial: TrialSpec, participant: ParticipantState) -> None:
        """Put the world in its initial state for a trial."""

    def step(self, dt: float) -> None:
        """Advance the physics by dt seconds."""
        raise NotImplementedError

    def stepper(self) -> Callable[[float], None]:
        """The callable the virtual clock calls once per control cycle (default: ``self.step``).

        A world whose physics live in another object returns that object's step
        itself, so the per-cycle path has no extra call; the world stays as written.
        """
        return self.step


class Criterion(PluginBase):
    """A success criterion: decides success from the result and the recorded streams."""

    @classmethod
    def metrics_used(cls, options: Any) -> Iterable[str]:
        """The metrics this criterion reads with these options (checked by ``validate``)."""
        return ()

    def evaluate(self, result: TrialResult, streams: Mapping[str, Any], trial: TrialSpec) -> bool | None:
        raise NotImplementedError


class Metric(PluginBase):
    """A metric computed after a trial from its result and recorded streams."""

    @classmethod
    def metric_names(cls, options: Any) -> Iterable[str] | None:
        """The names ``evaluate`` returns with these options; None: not declared (no check)."""
        return None

    def evaluate(self, result: TrialResult, streams: Mapping[str, Any], trial: TrialSpec) -> dict[str, float]:
        raise NotImplementedError


class EngineControl:
    """What an operator (TUI, CLI, tests) can do to a running engine. Every call is thread-safe.

    Prompts and questionnaires: the engine publishes an ``event`` document of
    kind "prompt" (data: id, prompt, choices, default) or "questionnaire"
    (data: id, questionnaire, participant, items) and blocks the trial until
    ``answer(id, value)`` arrives (value: a string, or item id -> answer for a
    questionnaire). Operator verdicts: an ``event`` of kind "verdict-needed"
    (data: index) is answered with ``verdict(index, success)``. Gated phases
    with ``until: operator_ready`` proceed when ``ready()`` is called.

    ``state`` is a :class:`softlab.states.RunState`; a request the state
    refuses (softlab.states.TRANSITIONS: pause once the run is done, resume
    when it is not paused ...) raises :class:`softlab.states.IllegalRequest`
    and changes nothing. ``emergency_stop`` is never refused.
    """

    state: RunState  # idle, running, paused, stopping, then done | stopped | aborted | failed

    def pause(self) -> None: ...
    def resume(self) -> None: ...
    def abort_trial(self) -> None: ...
    def stop(self, reason: str | None = None) -> None: ...  # reason: who or what stopped the run
    def emergency_stop(self) -> str | None: ...  # what was done, for the operator
    def note(self, text: str) -> None: ...
    def verdict(self, index: int, success: bool) -> None: ...
    def answer(self, prompt_id: str, value) -> None: ...
    def ready(self) -> None: ...

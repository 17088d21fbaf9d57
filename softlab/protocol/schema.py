"""The protocol format (version 1) as pydantic models, ``extra="forbid"`` everywhere.

This module is the single source of the format: ``softlab schema`` prints it
as JSON Schema and ``docs/protocols.md`` is checked against it by a test.
Plugin options stay plain mappings here; they are validated against each
plugin's own ``Options`` model by the loader, which knows the plugins.
"""

from __future__ import annotations

import re
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, field_validator, model_validator

FORMAT_VERSION = 1
PSEUDONYM = re.compile(r"^[A-Za-z][A-Za-z0-9_-]{0,15}$")
#: The longest protocol, phase, variable, stream, questionnaire or item name. Names become parts of
#: run ids, lock and export file names and column names: a 240-character protocol name validated, then
#: made a run id too long for a file name (most file systems take 255 bytes).
NAME_MAX = 64


def _bounded(what: str):
    """A validator refusing names longer than NAME_MAX, with what the name is for and what to do."""
    def check(v: str) -> str:
        if len(v) > NAME_MAX:
            raise ValueError(f"{what} is {len(v)} characters long, at most {NAME_MAX} are allowed "
                             "(it becomes part of run ids, file and column names): shorten it")
        return v

    return AfterValidator(check)


def _name(what: str, pattern: str | None = None, **kw: Any):
    """A bounded name type: the pattern (if any), then the length; the bound shows in the JSON Schema."""
    extra = {"maxLength": NAME_MAX}
    field = Field(pattern=pattern, json_schema_extra=extra, **kw) if pattern else Field(json_schema_extra=extra, **kw)
    return Annotated[str, field, _bounded(what)]


VariableName = _name("a variable name")
StreamName = _name("a stream name")


class Strict(BaseModel):
    # allow_inf_nan=False: a NaN limit would compare false with everything and switch its check off
    model_config = ConfigDict(extra="forbid", frozen=False, populate_by_name=True, allow_inf_nan=False)


class PluginRef(Strict):
    """A plugin by name with its options (validated by the plugin's Options model)."""

    plugin: str = Field(description="registered name of the plugin")
    options: dict[str, Any] = Field(default_factory=dict, description="the plugin's options")


class DeviceSpec(Strict):
    """One device of a rig: the device plugin, its options, its backend and its limits."""

    plugin: str = Field(description="registered name of the device plugin")
    options: dict[str, Any] = Field(default_factory=dict)
    backend: Literal["sim", "real"] | None = Field(
        None, description="overrides the rig's backend for this device"
    )
    limits: "Limits | None" = Field(None, description="limits for this device (tighter than the protocol's)")
    faults: "list[InjectedFault]" = Field(
        default_factory=list, description="faults injected into this device (rehearsal and tests; see docs/safety.md)"
    )


class Limits(Strict):
    """Safety limits enforced in the core between methods and devices (SI units)."""

    max_linear_velocity: float | None = Field(None, gt=0, description="m/s, on the norm")
    max_angular_velocity: float | None = Field(None, gt=0, description="rad/s, on the norm")
    max_linear_acceleration: float | None = Field(None, gt=0, description="m/s^2, on the norm")
    max_force: float | None = Field(None, gt=0, description="N; a reading beyond it is a fault")
    max_torque: float | None = Field(None, gt=0, description="N·m; a reading beyond it is a fault")
    max_current: float | None = Field(None, gt=0, description="A, magnitude of any coil/motor current command")
    max_pressure: float | None = Field(None, gt=0, description="Pa, pneumatic command")
    workspace_min: list[float] | None = Field(None, min_length=3, max_length=3, description="m, [x, y, z]")
    workspace_max: list[float] | None = Field(None, min_length=3, max_length=3, description="m, [x, y, z]")

    @model_validator(mode="after")
    def _box(self) -> "Limits":
        if (self.workspace_min is None) != (self.workspace_max is None):
            raise ValueError("workspace_min and workspace_max go together")
        if self.workspace_min is not None and any(
            lo >= hi for lo, hi in zip(self.workspace_min, self.workspace_max or [])
        ):
            raise ValueError("workspace_min must be below workspace_max on every axis")
        return self


class Rig(Strict):
    """A rig: named devices (role -> device) and the backend they use."""

    format: Literal[1] = 1
    name: str = "rig"
    description: str = ""
    backend: Literal["sim", "real"] = Field("sim", description="backend for every device")
    devices: dict[str, DeviceSpec] = Field(description="role -> device, e.g. arm, ft, hand")


def _check_levels(v: Any) -> Any:
    """Levels are text or finite numbers; YAML true/false would silently become 1/0."""
    if isinstance(v, list):
        for x in v:
            if isinstance(x, bool):
                raise ValueError(f"level {str(x).lower()} is a boolean; quote it ('{str(x).lower()}') "
                                 "or use words such as on/off")
            if isinstance(x, float) and x != x or x in (float("inf"), float("-inf")):
                raise ValueError("levels must be finite numbers or text")
    return v


class Variable(Strict):
    """An independent variable and its levels. Levels of within-subject variables are crossed."""

    levels: list[str | int | float] = Field(min_length=1)
    between: bool = Field(False, description="between-subject: each participant gets one level")
    description: str = ""

    @field_validator("levels", mode="before")
    @classmethod
    def _plain(cls, v: Any) -> Any:
        return _check_levels(v)

    @field_validator("levels")
    @classmethod
    def _unique(cls, v: list) -> list:
        if len({str(x) for x in v}) != len(v):
            raise ValueError("levels must be unique")
        return v


class Participants(Strict):
    """Who takes part: a count (ids P01, P02, ...) or explicit pseudonymous ids. No names."""

    kind: Literal["virtual", "human"] = "virtual"
    count: int | None = Field(None, ge=1, le=10000)
    ids: list[str] | None = Field(None, min_length=1, description="pseudonymous ids, e.g. P07")
    model: dict[str, Any] = Field(default_factory=dict, description="virtual participant model options")

    @model_validator(mode="after")
    def _count_or_ids(self) -> "Participants":
        if self.count is None and self.ids is None:
            raise ValueError("give either count or ids")
        if self.count is not None and self.ids is not None and self.count != len(self.ids):
            raise ValueError("count and ids disagree")
        return self

    @field_validator("ids")
    @classmethod
    def _pseudonyms(cls, ids: list[str] | None) -> list[str] | None:
        # a field validator (not the model's) so the error points at `ids`
        if ids is None:
            return ids
        bad = [i for i in ids if not PSEUDONYM.match(i)]
        if bad:
            raise ValueError(
                f"ids must be pseudonyms (a letter, then up to 15 letters, digits, _ or -): {bad[:3]}"
            )
        if len(set(ids)) != len(ids):
            raise ValueError("ids must be unique")
        return ids

    def id_list(self) -> list[str]:
        if self.ids is not None:
            return list(self.ids)
        n = self.count or 0
        width = max(2, len(str(n)))
        return [f"P{i + 1:0{width}d}" for i in range(n)]


class Counterbalance(Strict):
    """How the order of one variable's levels changes across participants."""

    variable: str
    scheme: Literal["none", "alternating", "latin_square"] = "alternating"


class Blinding(Strict):
    """Participant-facing codes instead of level names for the named variables."""

    variables: list[str] = Field(min_length=1)
    codes: dict[str, str] | Literal["auto"] = Field(
        "auto", description="level -> code, or 'auto' for seeded letter codes"
    )


class Gate(Strict):
    """When a phase may end before its cap: the operator says ready, or k successes in a row."""

    until: Literal["operator_ready", "successes_in_row"]
    k: int | None = Field(None, ge=1, description="successes in a row (for successes_in_row)")
    max_trials: int = Field(ge=1, description="cap on the phase's trials per participant")
    min_trials: int | None = Field(
        None, ge=0,
        description="required trials before the gate is checked (default: one round, repetitions x cells)",
    )

    @model_validator(mode="after")
    def _k(self) -> "Gate":
        if self.until == "successes_in_row" and self.k is None:
            raise ValueError("successes_in_row needs k")
        if self.min_trials is not None and self.min_trials > self.max_trials:
            raise ValueError("min_trials exceeds max_trials")
        return self


class Phase(Strict):
    """A block of trials: which variables it crosses, repetitions per cell, order and gating."""

    name: _name("a phase name", r"^[A-Za-z][A-Za-z0-9_-]*$")
    repetitions: int = Field(1, ge=1, le=100000, description="trials per cell")
    order: Literal["sequential", "random", "alternating", "blocked"] = "sequential"
    cross: list[str] | None = Field(None, description="variables crossed here (default: all within-subject)")
    levels: dict[str, list[str | int | float]] = Field(
        default_factory=dict, description="restrict variables to these levels in this phase"
    )
    gate: Gate | None = None

    @field_validator("levels", mode="before")
    @classmethod
    def _plain(cls, v: Any) -> Any:
        if isinstance(v, dict):
            for lv in v.values():
                _check_levels(lv)
        return v

    practice: bool = Field(False, description="a cut-off attempt still counts as practice")
    instructions: str = ""


class Criterion(Strict):
    """A success criterion plugin, or the operator's verdict."""

    plugin: str = Field(description="criterion plugin name, or 'operator'")
    options: dict[str, Any] = Field(default_factory=dict)


class Stream(Strict):
    """A recorded stream and its rate."""

    rate_hz: float = Field(gt=0, le=100000)
    description: str = ""
    # column -> unit, for the monitor's plots (e.g. {fx: N, mx: N·m}); columns not named are shown plain
    units: dict[_name("a column name"), Annotated[str, Field(max_length=16)]] = Field(default_factory=dict)


FAULT_KINDS = ("latency", "jitter", "freeze", "noise_burst", "raise")
#: which fields each injected fault kind takes besides the common ones
_FAULT_FIELDS = {
    "latency": {"delay_s", "jitter_s"},
    "jitter": {"jitter_s"},
    "freeze": set(),
    "noise_burst": {"amplitude"},
    "raise": {"error", "message"},
}
_FAULT_REQUIRED = {"latency": ("delay_s",), "jitter": ("jitter_s",), "noise_burst": ("amplitude",)}


class InjectedFault(Strict):
    """A fault injected between a device and its limit guard (softlab.hardware.faults), for rehearsals and tests."""

    kind: Literal["latency", "jitter", "freeze", "noise_burst", "raise"] = Field(description="what goes wrong")
    methods: list[str] | None = Field(
        None, min_length=1, description="device methods it affects (default: the readings for freeze and "
        "noise_burst, every method but safe_state/close otherwise)")
    trials: list[Annotated[int, Field(ge=0)]] | None = Field(
        None, min_length=1, description="schedule indices of the trials it may hit (default: every trial)")
    p: float = Field(1.0, ge=0, le=1, description="probability that a selected trial gets it (drawn from the trial's seed)")
    at_s: float = Field(0.0, ge=0, le=1e6, description="s after the trial's start (run clock) when it begins")
    at_call: int | None = Field(None, ge=1, le=10**9, description="begin at this call (1-based) of the affected methods instead")
    for_s: float | None = Field(None, gt=0, le=1e6, description="s it lasts (default: to the end of the trial)")
    delay_s: float | None = Field(None, ge=0, le=60, description="latency: s added to every affected call")
    jitter_s: float | None = Field(None, ge=0, le=60, description="latency, jitter: up to this many s more, uniform")
    amplitude: float | None = Field(None, gt=0, le=1e9, description="noise_burst: rms of the Gaussian noise added")
    error: Literal["DeviceFault", "RuntimeError", "OSError", "TimeoutError", "ValueError"] = Field(
        "DeviceFault", description="raise: the exception raised")
    message: str = Field("", max_length=200, description="raise: its message")

    @model_validator(mode="after")
    def _fields_of_kind(self) -> "InjectedFault":
        own = set().union(*_FAULT_FIELDS.values())
        wrong = sorted(f for f in own & self.model_fields_set if f not in _FAULT_FIELDS[self.kind])
        if wrong:
            raise ValueError(f"{', '.join(wrong)} {'does' if len(wrong) == 1 else 'do'} not apply to a '{self.kind}' fault "
                             f"(it takes: {', '.join(sorted(_FAULT_FIELDS[self.kind])) or 'only the common keys'})")
        if self.at_call is not None and "at_s" in self.model_fields_set:
            raise ValueError("give at_s (a time) or at_call (a call number), not both")
        missing = [f for f in _FAULT_REQUIRED.get(self.kind, ()) if getattr(self, f) is None]
        if missing:
            raise ValueError(f"a '{self.kind}' fault needs {', '.join(missing)}")
        return self


class FaultPolicy(Strict):
    """What a device fault does to the trial, and the faults injected by role."""

    policy: Literal["retry", "skip", "pause", "abort"] = "retry"
    retries: int = Field(2, ge=0, le=100)
    inject: dict[str, list[InjectedFault]] = Field(
        default_factory=dict, description="role -> faults injected into that device (added to the rig's own)")
    allow_real: bool = Field(
        False, description="allow injected faults on devices of the real backend (a faked reading moves a real "
        "robot: for rehearsals against the rehearsal servers)")


class QuestionItem(Strict):
    """One questionnaire item."""

    id: _name("an item id", r"^[A-Za-z][A-Za-z0-9_.-]*$")
    text: str
    type: Literal["categorical", "likert", "bipolar", "text"]
    choices: list[str] | None = Field(None, description="categorical choices")
    points: int | None = Field(None, ge=2, le=11, description="scale points (likert, bipolar)")
    anchors: list[str] | None = Field(None, description="labels of the scale ends")

    @model_validator(mode="after")
    def _shape(self) -> "QuestionItem":
        if self.type == "categorical" and not self.choices:
            raise ValueError("categorical items need choices")
        if self.type in ("likert", "bipolar") and self.points is None:
            raise ValueError(f"{self.type} items need points")
        if self.type == "bipolar" and (not self.anchors or len(self.anchors) != 2):
            raise ValueError("bipolar items need two anchors")
        return self


class Questionnaire(Strict):
    """Questions put to each participant at a point of the session."""

    name: _name("a questionnaire name")
    when: Literal["end_of_participant", "end_of_phase", "end_of_run"] = "end_of_participant"
    phase: str | None = Field(None, description="for end_of_phase: which phase")
    items: list[QuestionItem] = Field(min_length=1)


class Protocol(Strict):
    """An experimental protocol, format version 1."""

    format: Literal[1] = Field(description="protocol format version")
    name: _name("the protocol name", r"^[A-Za-z][A-Za-z0-9_.-]*$")
    description: str = ""
    rig: str | Rig = Field(description="a rig file name under devices/rigs/, a path, or an inline rig")
    backend: Literal["sim", "real"] | None = Field(None, description="overrides the rig's backend")
    world: PluginRef | None = Field(None, description="the simulated world (sim backend)")
    method: PluginRef
    variables: dict[VariableName, Variable] = Field(default_factory=dict)
    participants: Participants = Field(default_factory=lambda: Participants(count=1))
    counterbalance: Counterbalance | None = None
    blinding: Blinding | None = None
    phases: list[Phase] = Field(min_length=1)
    success: Criterion | None = None
    metrics: list[PluginRef] = Field(default_factory=list)
    streams: dict[StreamName, Stream] = Field(default_factory=dict)
    safety: Limits = Field(default_factory=Limits)
    faults: FaultPolicy = Field(default_factory=FaultPolicy)
    questionnaires: list[Questionnaire] = Field(default_factory=list)
    # strict: a quoted "7" or a boolean is a slip, not seed 7 or 1 (the range is seeds.SEED_LIMIT's)
    seed: int = Field(0, ge=0, lt=2**63, strict=True, description="run seed, 0 <= seed < 2**63")


DeviceSpec.model_rebuild()

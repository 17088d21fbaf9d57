"""A fake engine for the TUI tests: a real Bus, documents shaped as in softlab.engine.documents, recorded controls."""

from __future__ import annotations

import threading
from types import SimpleNamespace

import numpy as np

from softlab.api import EngineControl, TrialSpec
from softlab.engine.bus import Bus
from softlab.engine.documents import doc
from softlab.protocol.schema import Protocol

BLINDED_LEVELS = ("extended_patch", "single_patch")
CODES = {"extended_patch": "K7", "single_patch": "Q2"}
WALL0 = 1_767_225_600.0  # 2026-01-01T00:00:00Z


def protocol(blinded: bool = True) -> Protocol:
    data = {
        "format": 1,
        "name": "pick_place_demo",
        "rig": {"devices": {"arm": {"plugin": "fake_arm"}}},
        "method": {"plugin": "fake_method"},
        "variables": {
            "method": {"levels": list(BLINDED_LEVELS)},
            "box": {"levels": ["small"]},
        },
        "participants": {"count": 2},
        "phases": [
            {"name": "training", "repetitions": 1,
             "instructions": "Move the box to the target; keep one corner in contact."},
            {"name": "test", "repetitions": 1, "instructions": "Same task, once per condition."},
        ],
        "streams": {"ft": {"rate_hz": 1000, "description": "plate force (N)"}},
    }
    if blinded:
        data["blinding"] = {"variables": ["method"], "codes": dict(CODES)}
    return Protocol.model_validate(data)


def schedule(blinded: bool = True) -> list[TrialSpec]:
    out = []
    i = 0
    for p_index, participant in enumerate(("P01", "P02")):
        for phase in ("training", "test"):
            for level in BLINDED_LEVELS:
                codes = {"method": CODES[level]} if blinded else {}
                out.append(TrialSpec(i, phase, participant, {"method": level, "box": "small"}, codes, seed=100 + i,
                                     participant_index=p_index))
                i += 1
    return out


class FakeHandle(EngineControl):
    """What launch_live gets: bus, run id, loaded protocol, schedule; every control call is recorded."""

    def __init__(self, blinded: bool = True, run_id: str = "run-0001", wall_pace: float | None = None):
        self.run_id = run_id
        # wall_pace: stamp each document with a wall time (epoch s) of WALL0 + wall_pace × run-clock time,
        # so ETA and elapsed time on screen are deterministic
        self.wall_pace = wall_pace
        self.bus = Bus()
        self.loaded = SimpleNamespace(protocol=protocol(blinded))
        self.schedule = schedule(blinded)
        self.state = "running"
        self.calls: list[tuple] = []
        self.t = 0.0
        self.stopped = threading.Event()

    # -- controls (thread-safe: a list append) --------------------------------------
    def pause(self):
        self.calls.append(("pause",))

    def resume(self):
        self.calls.append(("resume",))

    def abort_trial(self):
        self.calls.append(("abort_trial",))

    def stop(self):
        self.calls.append(("stop",))
        self.stopped.set()

    def emergency_stop(self):
        self.calls.append(("emergency_stop",))

    def note(self, text):
        self.calls.append(("note", text))

    def verdict(self, index, success):
        self.calls.append(("verdict", index, success))
        # as the engine does: the verdict is recorded as an event, which the monitor reads back
        self.event("verdict", "success" if success else "failure", index=index,
                   data={"index": index, "success": success})

    def answer(self, prompt_id, value):
        self.calls.append(("answer", prompt_id, value))
        self.event("answer", str(value), data={"id": prompt_id, "value": value})

    def ready(self):
        self.calls.append(("ready",))

    def wait(self, timeout=None):
        return self.state

    # -- publishing documents as the engine would --------------------------------------
    def publish(self, type_, **fields):
        if self.wall_pace is not None:
            fields.setdefault("wall", WALL0 + self.wall_pace * self.t)
        self.bus.publish(doc(type_, self.run_id, self.t, **fields))

    def run_start(self):
        import yaml

        p = self.loaded.protocol
        text = yaml.safe_dump(p.model_dump(mode="json", exclude_none=True), sort_keys=False)
        self.publish("run-start", protocol_name=p.name, protocol_text=text, protocol_hash="x", versions={},
                     backend="sim", seed=0, schedule=[s.to_dict() for s in self.schedule],
                     participants=["P01", "P02"], wall_time="2026-01-01T00:00:00")

    def trial(self, index, success=True, states=("approach", "contact", "lift"), duration=2.0, samples=True):
        spec = self.schedule[index]
        self.publish("trial-start", index=index, attempt=0, spec=spec.to_dict())
        for s in states:
            self.publish("state", index=index, state=s)
        if samples:
            t = self.t + np.arange(0, duration, 1e-3)
            data = np.column_stack([t, np.sin(t), np.cos(t), 0.1 * t])
            self.publish("samples", index=index, attempt=0, stream="ft", columns=["t", "fx", "fy", "fz"], data=data)
        self.t += duration
        self.publish("trial-stop", index=index, attempt=0, status="done", success=success,
                     outcome="held" if success else "dropped", metrics={"time": duration}, notes="", data={})

    def event(self, kind, message="", index=None, data=None, **more):
        self.publish("event", index=index, kind=kind, message=message, data={**(data or {}), **more})

    def run_stop(self, status="done"):
        self.state = status
        self.publish("run-stop", status=status, reason="")

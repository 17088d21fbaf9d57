"""The ch. 4 trial's batched cycles (batch.py, ch4_kernel.c softlab_ch4_cycles) against the per-cycle path.

The batch runs whole 1 ms cycles in C: it must give the *same trial* as the
per-cycle fast path (SOFTLAB_CH4_BATCH=0), bit for bit: both are the same
float operations in the same order (the C is compiled without -ffast-math and
with -ffp-contract=off; no BLAS on the batched part), so every recorded
stream, metric, state and event is compared with exact equality. The guards
stay in force: limits that bind give the same limit events, an e-stop from
another thread stops the commands within a cycle, a rig with an injected
fault is never batched.
"""

from __future__ import annotations

import ctypes
import textwrap
import threading

import numpy as np
import pytest

from softlab.api import EmergencyStop, ParticipantState, TrialSpec
from softlab.errors import SoftlabError
from softlab.hardware.clock import VirtualClock, WallClock
from softlab.hardware.limits import guard_device, plain_guard
from softlab.hardware.loops import run_sim_loop
from softlab.protocol.schema import Limits
from softlab.testing import FakeTrialContext
from softlab_plugins.methods.cooperative_grasp import batch as batch_mod
from softlab_plugins.methods.cooperative_grasp import fast_kernel as fk

from .loopback import wait_for

pytestmark = pytest.mark.skipif(fk._compiler() is None or fk._cxx_compiler() is None,
                                reason="no C/C++ compiler to build the kernels")


# -- one trial without the engine (FakeTrialContext), per-cycle and batched -------------------------
def _trial(monkeypatch, controller: str, task: str, batch: str, guards: Limits | None = None, seed: int = 3,
           ctx_class=FakeTrialContext):
    from softlab_plugins.methods.cooperative_grasp.devices import sim_devices
    from softlab_plugins.methods.cooperative_grasp.method import CooperativeTransport
    from softlab_plugins.methods.cooperative_grasp.trial import Trial
    from softlab_plugins.methods.cooperative_grasp.world import CooperativeTransportWorld, WorldOptions

    monkeypatch.setenv(fk.ENV, "fast")
    monkeypatch.setenv(batch_mod.ENV, batch)
    world = CooperativeTransportWorld(WorldOptions(box={"size": [0.365, 0.34, 0.11], "mass": 0.4}), seed=seed)
    method = CooperativeTransport(CooperativeTransport.Options(task=task))
    devices = sim_devices(world)
    trial = TrialSpec(index=0, phase="test", participant="P01", levels={"controller": controller}, codes={},
                      seed=seed)
    part = ParticipantState(id="P01", kind="virtual", seed=seed, model={"skill": "naive"}, completed=())
    ctx = ctx_class(trial=trial, devices=devices, world=world, participant=part)
    if guards is not None:  # the engine's guards, over the same devices, on the loop's clock
        for role in ("arm", "ft"):
            ctx.devices[role] = guard_device(devices[role], role, guards, ctx.clock)
    world.reset(trial, part)
    return Trial(method, ctx), ctx, world


def _same_records(a: FakeTrialContext, b: FakeTrialContext) -> None:
    assert sorted(a.recorded) == sorted(b.recorded)
    for stream in a.recorded:
        ra, rb = a.recorded[stream], b.recorded[stream]
        assert len(ra) == len(rb), stream
        for (ta, ca), (tb, cb) in zip(ra, rb):
            assert np.array_equal(ta, tb), stream  # exact: the same operations in the same order
            assert sorted(ca) == sorted(cb)
            for col in ca:
                assert np.array_equal(ca[col], cb[col], equal_nan=True), (stream, col)


@pytest.mark.parametrize("controller", ["sp", "ep"])
@pytest.mark.parametrize("task", ["pick_and_place", "x"])
def test_the_batched_trial_is_the_per_cycle_trial_bit_for_bit(monkeypatch, controller, task):
    one, ctx1, w1 = _trial(monkeypatch, controller, task, "0")
    r1 = one.run()
    many, ctx2, w2 = _trial(monkeypatch, controller, task, "1")
    r2 = many.run()
    assert one.batch is None and one.batch_why_not == f"{batch_mod.ENV}=0"
    assert many.batch is not None and many.batch_why_not == ""
    ticks = round(w2.sim.t * 1000)
    assert r2.outcome == "placed" and ticks > 5000
    # most cycles ran in C: all but the record cycles (one in ten) and a few phase changes
    assert many.batch.cycles > 0.85 * ticks
    assert r1.metrics == r2.metrics and r1.outcome == r2.outcome and r1.data == r2.data
    _same_records(ctx1, ctx2)
    assert ctx1.events == ctx2.events and ctx1.states == ctx2.states
    assert w1.sim.t == w2.sim.t and w1.sim._xb == w2.sim._xb
    assert ctx1.clock.now() == ctx2.clock.now()  # advance_ticks: the same additions as per tick


def test_guards_that_bind_give_the_same_trial(monkeypatch):
    """Tight limits through plain guards: the batch hands every binding command to the guard."""
    lim = Limits(max_linear_velocity=0.03, max_linear_acceleration=0.4, max_force=60.0, max_torque=5.0,
                 workspace_min=[-1.0, -1.0, -1.0], workspace_max=[0.2, 1.0, 1.0])
    hits = []
    out = {}
    for mode in ("0", "1"):
        tr, ctx, world = _trial(monkeypatch, "ep", "pick_and_place", mode, guards=lim)
        seen = []
        for role in ("arm", "ft"):
            object.__getattribute__(ctx.devices[role], "_guard").on_limit = \
                lambda role, limit, req, applied, seen=seen: seen.append((role, limit, repr(req), repr(applied)))
        out[mode] = (tr.run(), ctx, tr, world)
        hits.append(seen)
    (r1, ctx1, _, _), (r2, ctx2, tr2, _) = out["0"], out["1"]
    assert tr2.batch is not None and tr2.batch.cycles > 1000
    kinds = {h[1] for h in hits[0]}
    assert {"max_linear_velocity", "max_linear_acceleration", "workspace"} <= kinds, kinds
    assert hits[0] == hits[1]  # every limit event, its values to the last bit (repr)
    assert r1.metrics == r2.metrics
    _same_records(ctx1, ctx2)


class _LoopContext(FakeTrialContext):
    """FakeTrialContext whose control loop is the core's run_sim_loop (the engine's sim loop)."""

    def control_loop(self, step, rate_hz, duration=None, max_ticks=None, on_fault=None, batch=None):
        return run_sim_loop(step, rate_hz, self.clock, duration=duration, max_ticks=max_ticks, on_fault=on_fault,
                            batch=batch)


def test_an_estop_from_another_thread_stops_the_batch_within_a_cycle(monkeypatch):
    lim = Limits(max_linear_velocity=0.25, max_force=60.0)
    ref, ctx_ref, _ = _trial(monkeypatch, "ep", "pick_and_place", "0", guards=lim, ctx_class=_LoopContext)
    ref.run()
    tr, ctx, world = _trial(monkeypatch, "ep", "pick_and_place", "1", guards=lim, ctx_class=_LoopContext)
    guard = object.__getattribute__(ctx.devices["arm"], "_guard")
    S = world.sim._fast.S
    seen = {}

    def estop():
        wait_for(lambda: ctx.clock.now() >= 2.0, cap=60.0)
        seen["t"] = S[fk.S_T]  # the world's time in C, read while the batch may be running
        guard.latch(timeout=5.0)
        seen["after"], seen["cmd"] = S[fk.S_T], S[fk.S_CMD:fk.S_CMD + 6]

    th = threading.Thread(target=estop)
    th.start()
    with pytest.raises(EmergencyStop):
        tr.run()
    th.join()
    assert tr.batch is not None and tr.batch.cycles > 0
    # the flag is read before every cycle: at most the cycle under way when it was set, then the guard refuses
    assert S[fk.S_T] <= seen["t"] + 2e-3 + 1e-12
    # once latch() returned no command reached the world (at most the world step of the cycle under way)
    assert S[fk.S_CMD:fk.S_CMD + 6] == seen["cmd"] and S[fk.S_T] <= seen["after"] + 1e-3 + 1e-12
    # what was recorded before the stop is the per-cycle trial's record up to there
    for stream, parts in ctx.recorded.items():
        got = np.concatenate([p[0] for p in parts])
        want = np.concatenate([p[0] for p in ctx_ref.recorded[stream]])[:len(got)]
        whole = len(np.concatenate([p[0] for p in ctx_ref.recorded[stream]]))
        assert np.array_equal(got, want) and 0 < len(got) < whole
        for col in parts[0][1]:
            g = np.concatenate([p[1][col] for p in parts])
            w = np.concatenate([p[1][col] for p in ctx_ref.recorded[stream]])[:len(g)]
            assert np.array_equal(g, w, equal_nan=True), (stream, col)


def test_the_batch_is_not_offered_with_a_real_clock_or_a_wrapped_device(monkeypatch):
    class WallContext(FakeTrialContext):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            self.clock = WallClock()

    tr, ctx, world = _trial(monkeypatch, "ep", "x", "1", ctx_class=WallContext)
    assert batch_mod.offer(tr) == (None, "the loop's clock is not a virtual clock")
    tr, ctx, world = _trial(monkeypatch, "ep", "x", "1")
    from softlab.hardware.faults import fault_device
    from softlab.protocol.schema import InjectedFault

    ctx.devices["ft"] = fault_device(ctx.devices["ft"], "ft", [InjectedFault(kind="noise_burst", amplitude=1.0,
                                                                              at_s=0.1, for_s=0.1)], ctx.clock)
    tr2 = type(tr)(_method(), ctx)
    assert batch_mod.offer(tr2)[0] is None and "F/T" in batch_mod.offer(tr2)[1]


def _method():
    from softlab_plugins.methods.cooperative_grasp.method import CooperativeTransport

    return CooperativeTransport(CooperativeTransport.Options(task="x"))


def test_the_switch_is_checked(monkeypatch):
    monkeypatch.setenv(batch_mod.ENV, "maybe")
    with pytest.raises(SoftlabError, match="SOFTLAB_CH4_BATCH"):
        batch_mod.enabled()
    monkeypatch.setenv(batch_mod.ENV, "off")
    assert batch_mod.enabled() is False


# -- the core's parts: the loop's batch, the clock's ticks, the guard's flag and helper ----------------
def test_the_sim_loop_runs_a_batch_and_advances_the_clock_by_its_ticks():
    stepped, calls = [], []
    clock = VirtualClock(step=lambda dt: stepped.append(dt))
    ref = VirtualClock()

    def batch(tick, n_left):
        calls.append((tick.index, n_left))
        return 0 if tick.index % 4 == 0 else min(3, n_left)

    def step(tick):
        assert tick.index % 4 == 0 or tick.index == 0
        return True

    stats = run_sim_loop(step, 1000.0, clock, max_ticks=23, batch=batch)
    for _ in range(23):
        ref.advance(1e-3)
    assert stats.ticks == 23 and stats.stopped_by == "max_ticks"
    assert clock.now() == ref.now()  # the same 23 additions
    assert len(stepped) == len([c for c in calls if c[0] % 4 == 0])  # the world stepped for step() ticks only
    assert calls[0] == (0, 23) and calls[1] == (1, 22)
    with pytest.raises(ValueError, match="batch ran"):
        run_sim_loop(step, 1000.0, VirtualClock(), max_ticks=5, batch=lambda tick, n: n + 1)


def test_latch_sets_the_flag_before_it_waits_for_the_lock():
    class Dev:
        def command_twist(self, tw):
            pass

        def safe_state(self):
            pass

    dev = Dev()
    proxy = guard_device(dev, "arm", Limits(), VirtualClock())
    ok, guard = plain_guard(proxy, lambda d: d is dev)
    assert ok and guard is object.__getattribute__(proxy, "_guard")
    assert plain_guard(dev, lambda d: d is dev) == (True, None)
    assert plain_guard(proxy, lambda d: False) == (False, None)
    flag = ctypes.c_int.from_address(guard.estop_address)
    assert flag.value == 0
    held, release = threading.Event(), threading.Event()

    def hold():
        with guard.lock:
            held.set()
            release.wait(10.0)

    th = threading.Thread(target=hold)
    th.start()
    held.wait(10.0)
    done = threading.Event()
    latcher = threading.Thread(target=lambda: (guard.latch(timeout=10.0), done.set()))
    latcher.start()
    assert wait_for(lambda: flag.value == 1)  # set while the lock is still held: a batch holding it sees it
    assert not done.is_set() and not guard.latched
    release.set()
    th.join()
    latcher.join()
    assert guard.latched
    with pytest.raises(EmergencyStop):
        proxy.command_twist(np.zeros(6))
    guard.reset()
    assert flag.value == 0 and not guard.latched


# -- through the engine and the store --------------------------------------------------------------------
def _protocol(tmp_path, safety: str = "", inject: str = "", trials: int = 2):
    text = f"""
format: 1
name: ch4_batch
rig: {_rig()}
world: {{plugin: cooperative_transport_world}}
method:
  plugin: cooperative_transport
  options:
    rate_hz: 1000
    timeout_s: 3.0
    tasks: {{short: {{displacement: [0.12, 0.0, 0.0]}}}}
    task: short
variables:
  controller: {{levels: [sp, ep]}}
participants: {{kind: virtual, count: 1, model: {{skill: skilled}}}}
phases:
  - name: test
    cross: [controller]
    repetitions: {trials // 2}
faults:
  policy: skip
{textwrap.indent(inject, '  ')}
{safety}
seed: 5
"""
    p = tmp_path / "p.yaml"
    p.write_text(text)
    return p


def _rig() -> str:
    from pathlib import Path

    return str(Path(__file__).resolve().parents[2] / "devices" / "rigs" / "ch4_sawyer_ft.yaml")


_OFFER = batch_mod.offer


def _engine_run(tmp_path, monkeypatch, mode: str, **kw):
    from softlab.engine.runner import run_protocol
    from softlab.store.read import read_store

    monkeypatch.setenv(batch_mod.ENV, mode)
    offered = []
    real_offer = _OFFER

    def spy(trial):
        b, why = real_offer(trial)
        offered.append((b, why))
        return b, why

    monkeypatch.setattr(batch_mod, "offer", spy)
    d = tmp_path / mode
    d.mkdir()
    store = d / "s.sqlite"
    rid = run_protocol(_protocol(d, **kw), store=store)
    reader = read_store(store)
    trials = [(r["index"], r["status"], r["outcome"], r["metrics"]) for r in reader.trial_rows(rid)]
    streams = {}
    for r in reader.trial_rows(rid):
        for s in ("wrench", "twist", "plate", "status", "box"):
            df = reader.stream(rid, s, index=r["index"], attempt=r["attempt"])
            streams[r["index"], s] = df.to_numpy(dtype=np.float64)
    events = [(e["index"], e["attempt"], e["t"], e["kind"], e["message"], e["data"]) for e in reader.events(rid)
              if e["kind"] not in ("run-start",)]
    reader.close()
    return trials, streams, events, offered


def _same_run(a, b):
    assert a[0] == b[0]
    assert a[1].keys() == b[1].keys()
    for k in a[1]:
        assert np.array_equal(a[1][k], b[1][k], equal_nan=True), k
    assert a[2] == b[2]


def test_through_the_engine_binding_limits_give_the_same_run(tmp_path, monkeypatch):
    safety = textwrap.dedent("""\
        safety:
          max_linear_velocity: 0.02
          max_linear_acceleration: 0.3
          max_force: 60
          workspace_min: [-1.0, -1.0, -1.0]
          workspace_max: [0.02, 1.0, 1.0]
        """)
    per_cycle = _engine_run(tmp_path, monkeypatch, "0", safety=safety)
    batched = _engine_run(tmp_path, monkeypatch, "1", safety=safety)
    assert all(b is None for b, _ in per_cycle[3])
    assert batched[3] and all(b is not None and b.cycles > 500 for b, _ in batched[3])
    limits = {e[5]["limit"] for e in batched[2] if e[3] == "limit"}
    assert {"max_linear_velocity", "max_linear_acceleration", "workspace"} <= limits, limits
    _same_run(per_cycle, batched)


def test_through_the_engine_an_injected_fault_runs_per_cycle_with_todays_result(tmp_path, monkeypatch):
    inject = "inject: {ft: [{kind: noise_burst, amplitude: 1000.0, at_s: 0.15, for_s: 0.05, trials: [0]}]}"
    per_cycle = _engine_run(tmp_path, monkeypatch, "0", inject=inject)
    batched = _engine_run(tmp_path, monkeypatch, "1", inject=inject)
    # the faulty F/T sits between device and guard: no batch, in either trial (the injector wraps the device)
    assert [b for b, _ in batched[3]] == [None, None]
    assert all("F/T" in why for _, why in batched[3])
    assert per_cycle[0][0][1] != "completed" or "fault" in str(per_cycle[0][0][2])
    _same_run(per_cycle, batched)


def test_through_the_engine_an_emergency_stop_mid_trial_stops_the_batched_arm(tmp_path, monkeypatch):
    """The operator's e-stop from another thread while the batch runs: the latch waits for the batch (it
    holds the guard's lock), the flag stops it within a cycle, the rig goes to its safe state and no
    command reaches the world after that; the trial ends aborted."""
    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol
    from softlab.store.read import read_store

    monkeypatch.setenv(batch_mod.ENV, "1")
    offered = []
    monkeypatch.setattr(batch_mod, "offer", lambda trial: offered.append(_OFFER(trial)) or offered[-1])
    d = tmp_path / "estop"
    d.mkdir()
    store = d / "s.sqlite"
    box = {}

    def obs(doc):
        # on the engine's thread: the e-stop comes from another one, at some point of the batched trial
        if doc["type"] == "samples" and doc.get("index") == 0 and "estop" not in box and doc["t"] >= 0.5:
            box["estop"] = threading.Thread(target=lambda: box.setdefault("said", box["h"].emergency_stop()))
            box["estop"].start()
        if doc["type"] == "event" and doc.get("kind") == "pause":
            threading.Thread(target=box["h"].stop).start()

    h = start_run(load_protocol(_protocol(d)), store=store, observers=[obs])
    box["h"] = h
    assert h.wait(60) == "stopped"
    box["estop"].join()
    assert box["said"] == "emergency stop: rig in its safe state"
    assert offered and offered[0][0] is not None and offered[0][0].cycles > 0
    sim = h.world.sim
    assert sim._fast.S[fk.S_CMD:fk.S_CMD + 6] == [0.0] * 6 and sim._cmd == (0.0,) * 6  # the safe state held
    reader = read_store(store)
    rows = {r["index"]: r["status"] for r in reader.trial_rows(h.run_id)}
    kinds = [e["kind"] for e in reader.events(h.run_id)]
    reader.close()
    assert rows[0] == "aborted" and "estop" in kinds

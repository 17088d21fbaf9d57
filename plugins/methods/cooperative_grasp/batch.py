"""A trial's control cycles many at a time in C (ch4_kernel.c ``softlab_ch4_cycles``), exactly as the per-cycle path.

:meth:`.trial.Trial.step` is one 1 ms cycle through Python: the F/T read,
the controller, the command, the phase, and the loop's world step. Most
cycles need none of Python: no record, no phase change, no limit that binds,
no operator plan. :class:`Batch` is the callable a trial gives
``ctx.control_loop(..., batch=...)`` (softlab.hardware.loops): at a tick it
runs whole cycles in one C call (the sim F/T sample with its pre-drawn
noise, the controller's fused step, the twist into the base frame, the
guards' predicates, the command, the world's substeps with the operator's
hand, the operator's bookkeeping, the virtual clock's additions), writes the
state back where the per-cycle path keeps it, and returns how many; the loop
then advances the clock without stepping the world.

What stops a batch, and why the result is the per-cycle one bit for bit:

- *before* a cycle, nothing of it done: the e-stop flag (the arm guard's,
  read before every cycle), the current phase's operator test (contact: the
  operator started; transport and place: tested here, they change only at a
  plan), the end of the F/T's noise rows, a reading a
  guard would refuse (a pose or sample that is not finite, a force or torque
  beyond the limit), a stamp that did not advance, a sample the controller
  refuses, ``n_left``; Python then runs that cycle through the per-cycle path;
- *partial*, after the controller stepped: the arm guard would change the
  twist (a velocity, acceleration or workspace limit binds, or a twist that
  is not finite), the approach ends (f_n >= contact_force), or the cycle is
  a record tick. The cycle is handed to :meth:`.trial.Trial.step` as
  pending and completed there from the command (through the guard, which
  records the limit event) or from the phase test on (the phase, the
  record; then the loop's world step), as the per-cycle code goes on from
  that point;
- *after* a whole cycle: the operator's plan is due (every 10 ms);
  :meth:`.operator.Operator.plan_due` runs it before the call returns.

The guards stay in force: the batch holds the arm guard's lock while it runs
(an e-stop's latch waits for it as for a command in flight; its flag, set
before the wait, stops the batch at the next cycle) and passes on only what
the guards would pass unchanged, through their own float operations
(softlab.hardware.limits ``LimitGuard.numbers``).

A batch is offered only where this is exactly the per-cycle path
(:func:`offer` says why not otherwise): the compiled world, controller and
smoother; the loop's virtual clock stepping this world; the arm and F/T the
world's own sim devices behind at most a plain limit guard (no fault
injector, no ``stall_at_s``); no injected faults in any device of the rig;
the world's own virtual operator.
``SOFTLAB_CH4_BATCH=0`` switches it off (the per-cycle path, for comparison).
"""

from __future__ import annotations

import os
import struct
import threading
from typing import Any

from softlab.errors import SoftlabError

ENV = "SOFTLAB_CH4_BATCH"

# the batch block B (offsets: the B_* #defines of ch4_kernel.c)
B_SINCE, B_NMAX, B_CONST, B_AG, B_FG, N_BATCH = 12, 44, 53, 59, 73, 78
R_PLAN = 9  # the call's reason: a whole cycle whose operator plan is due
_PHASES = {"approach": 0, "contact": 1, "transport": 2, "place": 3}
_MAX_RUN = 1 << 30  # cycles per call at most (n_left may be infinite)


def enabled() -> bool:
    """Whether ``SOFTLAB_CH4_BATCH`` lets a trial batch its cycles (default on; checked: a bad value is an error)."""
    value = os.environ.get(ENV, "1").strip().lower()
    if value in ("", "1", "on", "yes", "true"):
        return True
    if value in ("0", "off", "no", "false"):
        return False
    raise SoftlabError(f"{ENV}={value!r} is neither on nor off", hint="use 1 (the default) or 0 (one cycle a call)")


def offer(trial: Any) -> tuple["Batch | None", str]:
    """A :class:`Batch` for ``trial`` where it gives the per-cycle path's trial exactly, else (None, why not)."""
    from softlab.hardware.clock import VirtualClock
    from softlab.hardware.limits import plain_guard
    from softlab_plugins.arms.velocity_arm import SimVelocityArm
    from softlab_plugins.sensors.netft import SimNetFT, sim_sensor

    from .devices import SimOperator
    from .operator import Operator
    from .world import CooperativeTransportWorld

    if not enabled():
        return None, f"{ENV}=0"
    ctx = trial.ctx
    clock, world = getattr(ctx, "clock", None), getattr(ctx, "world", None)
    if type(clock) is not VirtualClock:
        return None, "the loop's clock is not a virtual clock"
    if not isinstance(world, CooperativeTransportWorld):
        return None, "the world is not the cooperative transport world"
    sim = world.sim
    fast = sim._fast
    if fast is None:
        return None, "the world runs the reference kernel"
    if clock.stepper != sim.step:
        return None, "the clock does not step this world"
    op = world.operator
    if type(op) is not Operator or sim.operator is not op or trial.operator is None:
        return None, "no virtual operator of this world"
    if not plain_guard(trial.operator, lambda d: type(d) is SimOperator and d._world is world and d._op is op)[0]:
        return None, "the operator role is not this world's virtual operator"
    ctrl = trial.controller
    ck = ctrl._ck
    if ck is None or ck.sm is None or trial.control != ck.step_floats:
        return None, "the controller's smoother is not compiled"
    ok, arm_guard = plain_guard(trial.arm, lambda d: type(d) is SimVelocityArm and d.sim is sim)
    if not ok:
        return None, "the arm is not this world's sim arm behind at most a plain limit guard"
    ft = sim_sensor(sim)
    ok, ft_guard = plain_guard(trial.ft, lambda d: d is ft) if type(ft) is SimNetFT else (False, None)
    if not ok:
        return None, "the F/T sensor is not this world's sim sensor behind at most a plain limit guard"
    if ft._stall is not None or ft._wrist_wrench is not None:
        return None, "the sim F/T sensor stalls (stall_at_s)"
    from softlab.hardware.faults import FaultyDevice

    if any(not plain_guard(dev, lambda d: not isinstance(d, FaultyDevice))[0] for dev in ctx.devices.values()):
        return None, "a device of the rig has injected faults"
    if arm_guard is not None and arm_guard.clock is not clock:
        return None, "the arm guard's clock is not the loop's"
    if fast.cycles_layout != N_BATCH:
        raise SoftlabError("the ch. 4 kernel's batch layout does not match batch.py",
                           hint=f"set {ENV}=0, and report it")
    return Batch(trial, sim, fast, op, ft, arm_guard, ft_guard), ""


class Batch:
    """``batch(tick, n_left)`` for the control loop: whole cycles of one trial in one C call (module docstring)."""

    def __init__(self, trial: Any, sim: Any, fast: Any, op: Any, ft: Any, arm_guard: Any, ft_guard: Any):
        import ctypes

        from .fast_kernel import S_CMD

        self.trial, self.sim, self.fast, self.op, self.ft = trial, sim, fast, op, ft
        self.c = trial.controller
        self.ck = self.c._ck
        self.arm_guard, self.ft_guard = arm_guard, ft_guard
        self.lock = arm_guard.lock if arm_guard is not None else threading.RLock()
        self.cycles = 0  # whole cycles run here (for tests and benchmarks)
        self.calls = 0
        self.B = B = (ctypes.c_double * N_BATCH)()
        n = sim._substeps
        dt = trial.dt
        self.h = dt if n == 1 else dt / n
        B[B_CONST:B_CONST + 6] = (dt, float(trial.record_every), float(n), float(trial.contact_force),
                                  float(op.p.reaction), float(op._plan_dt))
        self._estop = (ctypes.c_int * 1)() if arm_guard is None else None  # never set: no guard, no latch
        self._estop_at = ctypes.addressof(self._estop) if arm_guard is None else arm_guard.estop_address
        self._limits_seen = (None, None)
        self._noise = None
        self._noise_at = 0
        self._state = struct.Struct("15d").pack_into
        self._inputs = struct.Struct("9d").pack_into
        self._arm_limits = struct.Struct("14d").pack_into
        self._ft_limits = struct.Struct("5d").pack_into
        self._out = struct.Struct("44d").unpack_from
        self._cmd_out = struct.Struct("6d").unpack_from
        self._hh_at = (S_CMD + 13) * 8
        self._cmd_at = S_CMD
        ck_args = self.ck._fused_args  # K, the smoother, its step function
        S, P, O = fast._args
        self._head = (S, P, O, ck_args[0], ck_args[1], ck_args[2], ctypes.addressof(B))
        self._call = fast._cycles

    def _pack_limits(self) -> None:
        """The guards' limits into B (again only when a guard's limits were set anew)."""
        ga, gf, B = self.arm_guard, self.ft_guard, self.B
        if ga is None:
            B[B_AG] = 0.0
        else:
            vmax, wmax, amax, box = ga.numbers()[:4]
            lo, hi = box if box is not None else ((0.0,) * 3, (0.0,) * 3)
            self._arm_limits(B, B_AG * 8, 1.0, vmax is not None, vmax or 0.0, wmax is not None, wmax or 0.0,
                             amax is not None, amax or 0.0, box is not None, *lo, *hi)
        if gf is None:
            B[B_FG] = 0.0
        else:
            fmax, mmax = gf.numbers()[4:6]
            self._ft_limits(B, B_FG * 8, 1.0, fmax is not None, fmax or 0.0, mmax is not None, mmax or 0.0)
        self._limits_seen = (ga and ga.limits, gf and gf.limits)

    def __call__(self, tick: Any, n_left: float) -> int:
        tr = self.trial
        if tr._pending is not None or tr.done:
            return 0
        op = self.op
        state = tr.state
        phase = _PHASES.get(state)
        c, ck, ft = self.c, self.ck, self.ft
        if phase is None or self._planned(state) or c._faulted or ck._normal_in is not tr.normal or ft._k >= 4096:
            return 0
        # what ControlKernel.step and Compiled.step bring up to date before their C calls
        if c._kstale:
            ck.push()
        if c._sstale:
            ck.push_smoother()
        sim, fast = self.sim, self.fast
        if sim._stale:
            fast.push()
        noise = ft._scaled
        if noise is not self._noise:
            self._noise, self._noise_at = noise, noise.ctypes.data
        B, ga = self.B, self.arm_guard
        total = nctrl = ncmd = fallback = clip = 0
        with self.lock:
            if ga is not None:
                if ga.latched:
                    return 0
                v_last, t_last = ga.numbers()[6:]
            else:
                v_last, t_last = (0.0, 0.0, 0.0), 0.0
            gf = self.ft_guard
            if self._limits_seen != (ga and ga.limits, gf and gf.limits):
                self._pack_limits()
            last = c._last_stamp
            self._state(B, 0, tick.t, float(tick.index), *v_last, t_last, last is not None, last or 0.0,
                        float(ft._k), op.started, op.contact_time, op.t_start or 0.0, op._since_plan, 0.0, 0.0)
            self._inputs(B, B_NMAX * 8, n_left if n_left < _MAX_RUN else _MAX_RUN, float(phase),
                         *ft._bias_minus_offset, 4096.0)
            S = fast.S
            fast._hh_in(S, self._hh_at, self.h)
            sim._h = self.h
            while True:
                if op is not fast._op or op.plans != fast._op_plans:
                    fast.push_operator(op)
                self._call(*self._head, self._noise_at, self._estop_at)
                o = self._out(B)
                done = int(o[15])
                total += done
                nctrl += int(o[42])
                ncmd += int(o[43])
                fallback += int(o[13])
                clip += int(o[14])
                if done:  # the world's state (Compiled.step), the operator's after_step up to its plan
                    sim._T = T = fast._state_hand_out(S)
                    sim._xp, sim._Rp, sim._wrench, sim.t, sim.normal_force = T[22:25], T[35:44], T[51:57], T[48], T[49]
                    fast.have_fields = True
                    op.contact_time, op._since_plan = o[10], o[12]
                    if o[9] and not op.started:
                        op.started, op.t_start = True, o[11]
                if int(o[16]) != R_PLAN:
                    break
                op.plan_due(sim)  # then on, unless the plan ends the phase or the cycles run out
                if self._planned(state) or total >= n_left:
                    break
                B[B_NMAX] = n_left - total if n_left - total < _MAX_RUN else _MAX_RUN
                B[B_SINCE] = op._since_plan
            if nctrl:  # what the controller's and the F/T's Python keep (ControlKernel.step_floats, SimNetFT)
                ft._k = int(o[8])
                c._same = 0
                c._last_stamp = o[7]
                if fallback:
                    c.fallback_count += fallback
                if clip:
                    c.clip_count += clip
                T = ck._fused_out(ck.K, 6 * 8)
                d = c.last
                d._wrench, d._e_c, d._xi_d, d._twist = T[12:18], T[18:24], T[24:30], T[0:6]
                d.p_min, d.f_n, d.f_t, d.m_n = T[51], T[48], T[49], T[50]
                tr.last = (o[17:26], o[26:29])
            if ncmd:  # the last command (command_twist, the arm guard's last), perhaps after the last world step
                sim._cmd = self._cmd_out(S, self._cmd_at * 8)
                if ga is not None:
                    ga.commit_command(o[2:5], o[5])
        stage = int(o[41])
        if stage:
            tr._pending = (stage, o[17:26], o[26:29], o[29:35], o[35:41])
        self.cycles += total
        self.calls += 1
        return total

    def _planned(self, state: str) -> bool:
        """The current phase's test holds at the next cycle (Trial.contact_phase, transport, place): Python's."""
        op = self.op
        return (state == "contact" and op.t_start is not None) or (state == "transport" and op.phase >= 1.0) or \
            (state == "place" and op.t_done is not None)

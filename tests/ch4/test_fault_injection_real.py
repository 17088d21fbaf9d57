"""Faults on the ch. 4 real backends over loopback: the engine on a wall clock, a Net F/T over RDT/UDP and
MoveIt Servo over rosbridge (the rehearsal servers), with the fault proxies of softlab.testing_net between
them and the devices, or faults injected into the devices from the rig.

For each fault: the rig ends in its safe state (the last twist the robot got is zero, or the link is gone
and the robot's own dead man's switch holds it), the trial is failed with the fault's kind in its events,
the run follows its policy (abort: the second trial never runs) and every sample recorded before the fault
is in the store. Also: a lossy RDT link (drops, duplicates, reordering) is no fault, its losses are counted
and an older record never replaces a newer one; a SoftHand whose serial line drops faults.

Loopback only, ports from the OS; waits poll a condition with a generous cap; no timed assertion.
"""

from __future__ import annotations

import struct
import threading
import time

import pytest

from softlab.engine.runner import run_protocol
from softlab.errors import DeviceFault, RunFailed
from softlab.store.read import read_store
from softlab.testing_net import TcpProxy, UdpProxy
from softlab_plugins.sensors.netft import NetFTReal, NetFTRealOptions
from softlab_plugins.methods.cooperative_grasp.rehearsal import ArmModel, RdtSimulator, RosbridgeServer

from .loopback import wait_for

RATE = 100.0
DECIM = 2


def rows_through(cycle: int) -> int:
    """Rows recorded up to a fault in ``cycle``: every DECIM-th cycle before it, and the fault's own."""
    return len(range(0, cycle, DECIM)) + 1


# -- the RDT sequence counter under a lossy link ------------------------------------------
def test_a_lossy_rdt_link_is_no_fault_counts_its_losses_and_never_goes_back_in_time():
    """10 % dropped, 10 % duplicated, 10 % reordered: every read still succeeds, ``lost`` is exactly the
    sequence numbers that never arrived newer than the latest, and the reading kept is the newest record
    (each record carries its own sequence number as fx, so an older one would show)."""
    k = [0]

    def source():  # the simulator calls it once per record, after numbering it: fx = rdt_sequence
        k[0] += 1
        return [float(k[0]), 0.0, 0.0, 0.0, 0.0, 0.0]

    sim = RdtSimulator(source=source, max_records=400, rate_hz=2000.0)
    proxy = UdpProxy(("127.0.0.1", sim.port), seed=7, drop=0.1, duplicate=0.1, reorder=0.1)
    ft = NetFTReal(NetFTRealOptions(host="127.0.0.1", port=proxy.port, stale_timeout_s=5.0))
    try:
        assert wait_for(lambda: proxy.seen >= 400)
        assert wait_for(lambda: ft.received + ft.lost >= max(
            struct.unpack_from("!I", d)[0] for d in proxy.delivered) - 1)
        time.sleep(0.05)  # the last datagrams are on their way through loopback
        seqs = [struct.unpack_from("!I", d)[0] for d in proxy.delivered]
        assert proxy.dropped and proxy.duplicated and proxy.reordered  # the link really was lossy
        assert len(set(seqs)) < len(seqs) and seqs != sorted(seqs)
        newest, used = 0, 0
        for s in seqs:
            if s > newest:
                used += 1
                newest = s
        assert ft.received == used
        assert ft.lost == newest - seqs[0] + 1 - used
        w, _ = ft.read()
        assert w[0] == pytest.approx(newest)  # the newest record, not a late duplicate or a reordered one
    finally:
        ft.close()
        proxy.close()
        sim.close()


# -- the engine on the real backends ------------------------------------------------------
class Bench:
    """A loopback Net F/T and rosbridge robot, each behind a fault proxy, and the protocol that uses them."""

    def __init__(self, tmp_path, pose_topic: bool = False):
        self.tmp = tmp_path
        self.sim = RdtSimulator([0, 0, -1000000, 0, 0, 0], max_records=None, rate_hz=1000.0)
        self.udp = UdpProxy(("127.0.0.1", self.sim.port))
        self.arm = ArmModel(command_timeout_s=0.1)
        self.srv = RosbridgeServer(arm=self.arm, pose_rate_hz=200.0)
        self.tcp = TcpProxy(("127.0.0.1", self.srv.port))
        self.pose_topic = pose_topic

    def protocol(self, rig_faults: str = "{}", safety: str = "{}", policy: str = "abort", allow_real: bool = True):
        pose = "pose_topic: /ee_pose, pose_timeout_s: 0.2," if self.pose_topic else ""
        text = f"""
format: 1
name: ch4_real_faults
rig:
  name: loopback
  backend: real
  devices:
    arm:
      plugin: velocity_arm
      options: {{real: {{url: "ws://127.0.0.1:{self.tcp.port}", {pose} publish_rate_hz: 200, command_timeout_s: 0.5}}}}
    ft:
      plugin: ati_netft
      options: {{real: {{host: 127.0.0.1, port: {self.udp.port}, stale_timeout_s: 0.2}}}}
      {"faults: " + rig_faults if rig_faults != "{}" else ""}
method:
  plugin: cooperative_transport
  options: {{rate_hz: {RATE:g}, record_rate_hz: {RATE / DECIM:g}, controller: {{rate_hz: {RATE:g}}}, timeout_s: 1.5}}
phases: [{{name: test, repetitions: 2}}]
safety: {safety}
faults: {{policy: {policy}, retries: 0, allow_real: {"true" if allow_real else "false"}}}
"""
        p = self.tmp / "p.yaml"
        p.write_text(text)
        return p

    def run(self, path, trigger=None):
        store = self.tmp / "s.sqlite"
        th = None
        if trigger is not None:
            th = threading.Thread(target=trigger, daemon=True)
            th.start()
        try:
            run_id = run_protocol(path, store=store)
        except RunFailed:
            run_id = read_store(store).runs()[0]["id"]
        if th is not None:
            th.join(5)
        return read_store(store), run_id

    def twist_published_after(self, n: int):
        """A trigger: once the trial has commanded n twists (the arm republishes only while connected)."""
        start = [None]

        def reached():
            if start[0] is None and self.srv.publishes():
                start[0] = len(self.srv.publishes())
            return start[0] is not None and len(self.srv.publishes()) >= start[0] + n

        return reached

    def close(self):
        for x in (self.tcp, self.srv, self.udp, self.sim):
            x.close()


@pytest.fixture
def bench(tmp_path, request):
    b = Bench(tmp_path, pose_topic=getattr(request, "param", False))
    yield b
    b.close()


def check_fault(store, run_id, kind: str):
    """The common promises: run aborted after trial 0, trial 0 failed with ``kind``, samples kept."""
    assert store.run(run_id)["status"] == "aborted"
    trials = store.trial_rows(run_id)
    assert [(t["index"], t["status"]) for t in trials] == [(0, "failed")]
    faults = [e for e in store.events(run_id, kind="fault") if e["index"] == 0]
    assert faults and faults[0]["data"]["fault_kind"] == kind, faults
    rows = len(store.stream(run_id, "status", index=0))
    (loop,) = store.events(run_id, kind="loop")
    ticks = loop["data"]["ticks"]
    if "cycle" in faults[0]["data"]:  # the method caught it: the fault's cycle is recorded too
        assert faults[0]["data"]["zero_twist_cycle"] == faults[0]["data"]["cycle"]
        assert rows == rows_through(faults[0]["data"]["cycle"])
    else:  # the loop ended in it (watchdog): every completed cycle's row
        assert rows == (ticks + DECIM - 1) // DECIM
    return trials[0], faults[0]


def last_twist_zero(srv):
    return all(v == 0.0 for part in ("linear", "angular") for v in srv.publishes()[-1]["msg"]["twist"][part].values())


def test_the_net_ft_link_goes_silent_mid_trial(bench):
    """Every RDT record dropped from the 30th twist on: the F/T's stale timeout faults the trial."""
    reached = bench.twist_published_after(30)

    def trigger():
        if wait_for(reached):
            bench.udp.blackhole = True

    store, run_id = bench.run(bench.protocol(), trigger)
    check_fault(store, run_id, "stale")
    assert wait_for(lambda: last_twist_zero(bench.srv))


def test_the_rosbridge_websocket_is_closed_mid_trial(bench):
    """The TCP link under the websocket is cut (and stays down): the next command is a connection fault.
    Nothing more reaches the robot; its own command timeout (MoveIt Servo's) is what stops it."""
    reached = bench.twist_published_after(30)

    def trigger():
        if wait_for(reached):
            bench.tcp.cut()

    store, run_id = bench.run(bench.protocol(), trigger)
    check_fault(store, run_id, "connection")


@pytest.mark.parametrize("bench", [True], indirect=True)
def test_the_robot_stops_publishing_its_state(bench):
    """The robot's messages stop coming (the proxy swallows them) while our twists still reach it: the pose
    goes stale within pose_timeout_s, the cycle that finds it commands zero, and the robot gets that zero."""
    reached = bench.twist_published_after(30)

    def trigger():
        if wait_for(reached):
            bench.tcp.mute_down = True

    store, run_id = bench.run(bench.protocol(), trigger)
    check_fault(store, run_id, "stale")
    assert wait_for(lambda: last_twist_zero(bench.srv))


@pytest.mark.parametrize("faults, safety, kind", [
    ("[{kind: freeze, at_s: 0.1}]", "{}", "stale"),
    ("[{kind: latency, delay_s: 0.03, at_s: 0.1}]", "{}", "watchdog"),
    ("[{kind: raise, at_call: 20, message: RDT socket error}]", "{}", "injected"),
    ("[{kind: noise_burst, amplitude: 1000.0, at_s: 0.1}]", "{max_force: 60}", "limit"),
], ids=["freeze", "latency", "raise", "noise_burst"])
def test_faults_injected_into_the_real_net_ft(bench, faults, safety, kind):
    """Faults declared on the rig's real F/T: each ends trial 0 safe and marked; the run aborts."""
    store, run_id = bench.run(bench.protocol(rig_faults=faults, safety=safety))
    trial, fault = check_fault(store, run_id, kind)
    injected = store.events(run_id, kind="fault-injected")
    assert injected and injected[0]["data"]["device"] == "ft" and injected[0]["index"] == 0
    assert wait_for(lambda: last_twist_zero(bench.srv))


def test_faults_on_a_real_device_need_allow_real(bench):
    """A faked reading moves a real robot: injecting into a real-backend device is a located error unless
    the protocol says faults.allow_real (validate and run both refuse it)."""
    from softlab.cli.validate import check_file

    p = bench.protocol(rig_faults="[{kind: freeze}]", allow_real=False)
    r = check_file(p)
    assert not r["ok"]
    (problem,) = r["problems"]
    assert problem["key"] == "rig.devices.ft.faults[0]" and problem["line"] and "real backend" in problem["message"]
    assert "allow_real" in problem["hint"]
    with pytest.raises(Exception, match="real backend"):
        run_protocol(p, store=bench.tmp / "s.sqlite")
    r = check_file(bench.protocol(rig_faults="[{kind: freeze}]"))
    assert r["ok"] and r["injected_faults"] == {"ft": ["freeze"]}


# -- a SoftHand whose serial line drops -------------------------------------------------------
def test_a_softhand_whose_serial_line_drops_faults_and_does_not_raise_a_serial_error():
    """The qbAPI emulator behind a TCP proxy standing for the cable: after the cut, a reading is a
    DeviceFault of kind connection (it was pyserial's SerialException, which no fault path names)."""
    from softlab_plugins.hands.pisa_iit_softhand import qbapi
    from softlab_plugins.hands.pisa_iit_softhand.device import QbSoftHand

    emu = qbapi.SoftHandEmulator()
    proxy = TcpProxy(("127.0.0.1", emu.port))
    hand = QbSoftHand(f"socket://127.0.0.1:{proxy.port}", timeout=0.2, allow_emulator=True)
    try:
        hand.set_closure(0.5)
        assert hand.closure() == pytest.approx(0.5)
        proxy.cut()
        for call in (hand.closure, lambda: hand.set_closure(0.2)):
            with pytest.raises(DeviceFault) as err:
                call()
            assert err.value.kind == "connection"
        hand.safe_state()  # never raises, even on a dead line
    finally:
        hand.close()
        proxy.close()
        emu.close()


def test_the_proxies_forward_to_loopback_only():
    with pytest.raises(ValueError, match="loopback"):
        UdpProxy(("192.0.2.1", 49152))
    with pytest.raises(ValueError, match="loopback"):
        TcpProxy(("192.0.2.1", 9090))

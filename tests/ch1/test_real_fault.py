"""A real SoftHand (the firmware emulator) that stops answering mid-run: DeviceFault, safe state, data kept."""

import sys
import types

import pytest

from softlab.api import Method, TrialResult
from softlab.engine.runner import run_protocol
from softlab.hookspecs import hookimpl
from softlab.plugins import PluginManager
from softlab.store.read import read_store
from softlab_plugins.hands.pisa_iit_softhand import qbapi

STATE = {}


class Probe(Method):
    """Close the hand halfway and read it back; the second trial finds the hand mute."""

    name = "ch1_probe"
    summary = "test probe"
    roles = {"hand": "Hand"}

    def run_trial(self, ctx):
        hand = ctx.devices["hand"]
        if ctx.trial.index == 1:
            STATE["emu"].mute = True
        hand.set_closure(0.5)
        return TrialResult(success=True, metrics={"closure": hand.closure()})


@pytest.fixture
def probe_pm():
    mod = types.ModuleType("ch1_probe_plugin")

    @hookimpl
    def register_methods(register):
        register(Probe)

    mod.register_methods = register_methods
    sys.modules[mod.__name__] = mod
    yield PluginManager(extra=[("ch1_probe_plugin", mod)])
    sys.modules.pop(mod.__name__, None)


def test_mute_hand_faults_the_trial_goes_safe_and_keeps_the_first_result(tmp_path, probe_pm):
    emu = qbapi.SoftHandEmulator()
    STATE["emu"] = emu
    try:
        proto = tmp_path / "p.yaml"
        proto.write_text(f"""
format: 1
name: ch1_real_fault
rig:
  name: emulated
  backend: real
  devices:
    hand:
      plugin: pisa_iit_softhand
      options: {{port: "{emu.url}", allow_emulator: true, timeout: 0.2}}
method:
  plugin: ch1_probe
variables:
  step: {{levels: [a, b]}}
phases:
  - name: probe
    cross: [step]
    repetitions: 1
faults: {{policy: skip, retries: 0}}
""")
        store = tmp_path / "s.sqlite"
        try:
            run_id = run_protocol(proto, store=store, pm=probe_pm)
        except Exception as exc:  # a run that ends "failed" is fine here: the store is what matters
            run_id = read_store(store).runs()[0]["run_id"] if hasattr(exc, "exit_code") else None
            assert run_id is not None, exc
        trials = read_store(store).trials(run_id)
        first = trials[trials["index"] == 0].iloc[0]
        assert first["m.closure"] == pytest.approx(0.5)
        second = trials[trials["index"] == 1]
        assert not second["success"].fillna(False).astype(bool).any()
        assert (second["status"] == "failed").all() and second["outcome"].str.contains("DeviceFault").all()
        assert "fault" in [e["kind"] for e in read_store(store).events(run_id)]
        assert emu.disconnected.wait(10)
        assert qbapi.activate(1, False) in emu.log and not emu.active
    finally:
        emu.close()

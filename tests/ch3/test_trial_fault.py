"""A trial through the real engine whose Mag-Gripper link drops mid-grasp: the firmware's watchdog turns the
magnet off (read from the chip's pins) and the engine marks the trial failed, with the driver's fault as an event."""

import types

import pytest
from pydantic import BaseModel, ConfigDict

from softlab.api import Method, TrialResult
from softlab.hookspecs import hookimpl

PROTOCOL = """\
format: 1
name: mag-gripper-link-drop
rig:
  name: mag-gripper-bench
  backend: real
  devices:
    gripper: {{plugin: mag_gripper, options: {{port: "{port}", timeout: 0.5}}}}
method: {{plugin: mag_grasp_probe}}
participants: {{kind: virtual, count: 1}}
phases:
  - name: grasp
    repetitions: 1
success: {{plugin: result}}
faults: {{policy: skip}}
seed: 3
"""


class GraspProbe(Method):
    """Pre-grasp, then wait for the contact; the test cuts the link during the first trial's wait."""

    name = "mag_grasp_probe"
    summary = "test method: one Mag-Gripper grasp attempt"
    roles = {"gripper": "Gripper"}
    on_pre_grasp = None

    class Options(BaseModel):
        """No options."""

        model_config = ConfigDict(extra="forbid")

    def run_trial(self, ctx) -> TrialResult:
        g = ctx.devices["gripper"]
        g.pre_grasp(0.0, True)
        if GraspProbe.on_pre_grasp is not None:
            GraspProbe.on_pre_grasp(ctx.trial.index)
        contact = g.wait_contact(3.0)
        return TrialResult(success=contact, outcome="grasped" if contact else "no_contact")


@pytest.fixture
def pm():
    from softlab.plugins import PluginManager, set_plugin_manager
    import softlab_plugins.criteria.plugin as criteria
    import softlab_plugins.grippers.mag_gripper.plugin as mag_gripper

    probe = types.ModuleType("mag_grasp_probe_plugin")
    probe.register_methods = hookimpl(lambda register: register(GraspProbe))
    m = PluginManager(load_entry_points=False)
    for mod, name in ((probe, "probe"), (criteria, "criteria"), (mag_gripper, "mag_gripper")):
        m.add(mod, name=name)
    set_plugin_manager(m)
    yield m
    set_plugin_manager(None)
    GraspProbe.on_pre_grasp = None


def test_link_drop_mid_grasp_fails_the_trial_and_the_magnet_is_off(pm, emu, tmp_path):
    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol
    from softlab.store.read import read_store

    from .test_firmware import until

    pins_after = {}

    def on_pre_grasp(index):
        assert until(lambda: emu.pins()["mag"] == 1, 1.0)
        emu.drop()
        assert until(lambda: emu.pins()["led"] == 1, 2.0)  # the firmware's watchdog tripped
        pins_after.update(emu.pins())

    GraspProbe.on_pre_grasp = on_pre_grasp
    path = tmp_path / "mag.yaml"
    path.write_text(PROTOCOL.format(port=emu.port))
    h = start_run(load_protocol(path, pm=pm), store=tmp_path / "store.sqlite", pm=pm, headless=True)
    assert h.wait(60) == "done"
    with read_store(tmp_path / "store.sqlite") as r:
        rows = [x for x in r.trial_rows(h.run_id) if x["final"]]
        faults = r.events(h.run_id, kind="fault")
    assert pins_after["mag"] == 0 and pins_after["in1"] == 0 and pins_after["in2"] == 0
    assert rows[0]["status"] == "failed"
    assert [(x["status"], x["outcome"]) for x in rows] == [("failed", "fault: connection (DeviceFault)")]
    assert len(faults) == 1
    assert faults[0]["data"]["device"] == "gripper" and faults[0]["data"]["fault_kind"] == "connection"

"""Rig building: devices built for the backend, checked against the method's roles, behind guards."""

import pytest

from softlab.errors import ProtocolError
from softlab.hardware.interfaces import Arm
from softlab.hardware.rig import build_rig, device_protocol


def test_devices_are_checked_against_the_roles_protocols(pm, write_protocol):
    from softlab.protocol.loader import load_protocol

    loaded = load_protocol(write_protocol(), pm=pm)
    rig = build_rig(loaded, pm=pm, roles={"arm": "Arm", "ft": "force_torque_sensor"})
    assert isinstance(rig.devices["arm"], Arm) and rig.backends == {"arm": "sim", "ft": "sim"}
    with pytest.raises(ProtocolError) as e:
        build_rig(loaded, pm=pm, roles={"arm": "Gripper"})
    p = e.value.problems[0]
    assert "not a Gripper" in p.message and "set_opening" in p.message
    assert p.where.path == ("rig", "devices", "arm", "plugin")
    with pytest.raises(ProtocolError, match="unknown device interface"):
        device_protocol("Grabber")


def test_safe_state_never_raises_and_reports(pm, write_protocol):
    from softlab.protocol.loader import load_protocol

    rig = build_rig(load_protocol(write_protocol(), pm=pm), pm=pm, roles={})

    def broken():
        raise OSError("serial port gone")

    rig.raw["arm"].safe_state = broken
    errs = rig.safe_state()
    assert errs == ["arm: OSError: serial port gone"]
    assert rig.close()  # still closes the others, never raises


def test_a_device_without_the_backend_is_bad_input(pm, write_protocol):
    import dataclasses

    import fakes_engine
    from softlab.hookspecs import hookimpl
    from softlab.protocol.loader import load_protocol

    class SimOnlyFT(fakes_engine.FakeFT):
        name = "sim_only_ft"
        backends = ("sim",)

    class P:
        @hookimpl
        def register_sensors(self, register):
            register(SimOnlyFT)

    pm.add(P(), name="sim_only")
    path = write_protocol()
    path.write_text(path.read_text().replace("plugin: fake_ft", "plugin: sim_only_ft"))
    loaded = dataclasses.replace(load_protocol(path, pm=pm), backend="real")
    with pytest.raises(ProtocolError) as e:
        build_rig(loaded, pm=pm, roles={})
    assert "no 'real' backend" in e.value.problems[0].message
    assert e.value.problems[0].where.path == ("rig", "devices", "ft")

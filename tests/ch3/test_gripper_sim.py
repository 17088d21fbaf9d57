"""The Mag-Gripper plugin: linkage, the sim backend's configurations, the guard proxy, registration."""

import math

import pytest

from softlab.errors import DeviceFault
from softlab.hardware.interfaces import Gripper
from softlab.hardware.limits import guard_device
from softlab_plugins.grippers.mag_gripper import linkage as lk
from softlab_plugins.grippers.mag_gripper.sim import SimMagGripper


def test_linkage_end_points_and_half_opening():
    assert lk.counts_for_opening(lk.OPEN_WIDTH) == lk.POT_OPEN
    assert lk.counts_for_opening(0.0) == lk.POT_CLOSED
    assert lk.opening_from_counts(lk.POT_HALF) == pytest.approx(lk.HALF_OPENING, abs=1e-4)
    assert lk.magnet_extension(lk.POT_OPEN) > lk.magnet_extension(lk.POT_CLOSED)  # most prominent when open
    for bad in (math.nan, math.inf, -0.01, 0.131):
        with pytest.raises(ValueError):
            lk.counts_for_opening(bad)


def test_conf_of_the_thesis():
    assert lk.conf(True, True, "open") == "pre_grasping"
    assert lk.conf(False, False, "close") == "grasping"
    assert lk.conf(False, False, "half") == "release"


def test_sim_configurations_pre_grasp_contact_grasp_release():
    g = SimMagGripper()
    assert isinstance(g, Gripper)
    g.pre_grasp()
    g.step(2.0)
    assert g.configuration() == "pre_grasping" and g.magnet_on
    assert g.opening() == pytest.approx(lk.OPEN_WIDTH, abs=0.004)
    g.set_contact_force(2.0)
    assert g.wait_contact(1.0)
    assert g.configuration() == "grasping" and not g.magnet_on
    g.step(2.0)
    assert g.opening() < 0.004
    g.set_contact_force(0.0)
    g.release()
    g.step(2.0)
    assert g.configuration() == "release"
    assert g.opening() == pytest.approx(lk.HALF_OPENING, abs=0.004)
    assert [name for _, name, _ in g.events()] == ["CONTACT"]


def test_sim_contact_is_debounced():
    g = SimMagGripper()
    g.pre_grasp()
    g.set_contact_force(2.0)
    g.step(0.002)  # two samples over the threshold: not yet a contact
    g.set_contact_force(0.0)
    g.step(0.01)
    assert g.state() == "PRE"


def test_sim_fsr_never_triggers_times_out():
    g = SimMagGripper()
    g.pre_grasp(timeout=0.5)
    assert g.wait_contact(2.0) is False
    assert g.configuration() == "idle" and not g.magnet_on
    assert [name for _, name, _ in g.events()] == ["TIMEOUT"]


def test_sim_duty_limit_holds_the_heat_budget():
    g = SimMagGripper()
    g.configure("DUTY", 300)
    g.pre_grasp()
    on = 0
    for _ in range(3000):
        g.step(0.001)
        on += g.magnet_on
        assert g.status()["heat_ms"] <= 300
    assert 0.4 < on / 3000 < 0.7  # about half the time on once the budget is spent
    assert "DUTY" in [name for _, name, _ in g.events()]


def test_sim_without_the_magnet_still_grasps_on_contact():
    g = SimMagGripper()
    g.pre_grasp(magnet=False)  # §3.3.3
    g.step(0.1)
    assert not g.magnet_on
    g.set_contact_force(1.0)
    assert g.wait_contact(0.1)


def test_guard_proxy_declares_the_commands_and_refuses_the_world_side():
    g = guard_device(SimMagGripper(), "gripper", None, None)
    g.pre_grasp(0.0, True)
    assert g.configuration() == "pre_grasping"
    with pytest.raises(DeviceFault):
        g.set_threshold(math.nan)
    with pytest.raises(DeviceFault) as exc:
        g.set_contact_force(5.0)  # only the world sets the contact: a method cannot fake one
    assert exc.value.kind == "undeclared"
    g.safe_state()
    assert g.magnet() is False


def test_nan_contact_force_from_a_world_refused():
    with pytest.raises(DeviceFault):
        SimMagGripper().set_contact_force(math.nan)


def test_registered_and_port_checked():
    from softlab.plugins import get_plugin_manager

    from softlab_plugins.grippers.mag_gripper.device import MagGripper

    found = get_plugin_manager().find_device("mag_gripper")
    assert found.cls is MagGripper and found.kind == "gripper"
    assert MagGripper.Options(port="/dev/rfcomm1").port == "/dev/rfcomm1"
    with pytest.raises(ValueError):
        MagGripper.Options(port="spy:///dev/ttyUSB0?file=x")
    g = MagGripper.build(MagGripper.Options(), "sim", None, "gripper")
    assert g.state() == "IDLE"


def test_rig_file_validates_and_a_url_port_is_one_located_error():
    from pathlib import Path

    from softlab.plugins import PluginManager
    from softlab.protocol.loader import check_rig_text

    path = Path(__file__).resolve().parents[2] / "devices" / "rigs" / "ch3_mag_gripper.yaml"
    text = path.read_text(encoding="utf-8")
    pm = PluginManager()
    assert check_rig_text(text, path=path, pm=pm)[1] == []
    _, problems = check_rig_text(text.replace("/dev/rfcomm0", "spy:///dev/rfcomm0?file=out.txt"), path=path, pm=pm)
    assert len(problems) == 1
    assert problems[0].where.path == ("devices", "gripper", "options", "port") and problems[0].where.line == 12
    assert "not a serial device" in problems[0].message

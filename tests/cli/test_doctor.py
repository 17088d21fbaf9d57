"""`softlab doctor`: each check in a monkeypatched environment, its fix, the exit code and --json."""

from __future__ import annotations

import json
import os
import shutil
import socket
from collections import namedtuple

import pytest

from softlab.cli import doctor as doc
from softlab.cli.app import main


def run(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    out = capsys.readouterr()
    assert "Traceback" not in out.err
    return exc.value.code, out.out, out.err


@pytest.fixture
def quick(monkeypatch, tmp_path):
    """A fast, healthy baseline: one light requirement, no serial ports, plenty of disk."""
    monkeypatch.setattr(doc, "requirements", lambda: ["numpy>=1"])
    monkeypatch.setattr(doc, "serial_ports", lambda patterns=(): [])
    monkeypatch.setattr(doc, "_groups_of_user", lambda: set())
    monkeypatch.setenv("SOFTLAB_STORE", str(tmp_path / "s.sqlite"))
    return tmp_path


def by_name(out: str) -> dict:
    return {c["name"]: c for c in json.loads(out)["checks"]}


def test_healthy_environment_exits_0_with_json(quick, capsys):
    code, out, _ = run(["doctor", "--json"], capsys)
    data = json.loads(out)
    assert code == 0 and data["ok"] is True
    checks = by_name(out)
    assert checks["package numpy"]["status"] == "ok"
    assert checks["mujoco"]["status"] == "ok"
    assert checks["plugins"]["status"] == "ok"
    assert any(n.startswith("disk for") and c["status"] == "ok" for n, c in checks.items())


def test_a_missing_package_fails_with_the_fix(quick, monkeypatch, capsys):
    monkeypatch.setattr(doc, "requirements", lambda: ["numpy>=1", "softlab-surely-not-installed>=1.0"])
    code, out, _ = run(["doctor"], capsys)
    assert code == 1
    assert "FAIL  package softlab-surely-not-installed: not installed" in out
    assert "fix: pip install 'softlab-surely-not-installed>=1.0'" in out


def test_a_version_outside_the_requirement_fails(quick):
    c = doc.check_package("numpy<1")
    assert c.status == "fail" and "softlab needs <1" in c.detail


def test_an_installed_package_that_does_not_import_fails(quick, monkeypatch):
    monkeypatch.setitem(doc.MODULES, "numpy", "numpy_module_that_is_not_there")
    c = doc.check_package("numpy>=1")
    assert c.status == "fail" and "import numpy_module_that_is_not_there" in c.detail


def test_an_old_python_fails():
    assert doc.check_python((3, 10, 4)).status == "fail"
    assert doc.check_python((3, 12, 0)).status == "ok"


def test_mujoco_that_cannot_load_a_model_fails(monkeypatch):
    monkeypatch.setattr(doc, "MUJOCO_XML", "<mujoco><worldbody><geom type='nonsense'/></worldbody></mujoco>")
    c = doc.check_mujoco()
    assert c.status == "fail" and "mujoco" in c.fix


def test_no_disk_space_fails(quick, monkeypatch, capsys):
    Usage = namedtuple("Usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: Usage(10 << 30, (10 << 30) - (5 << 20), 5 << 20))
    code, out, _ = run(["doctor", "--json"], capsys)
    assert code == 1
    disk = [c for n, c in by_name(out).items() if n.startswith("disk for")][0]
    assert disk["status"] == "fail" and "less than" in disk["detail"] and "--store" in disk["fix"]


def test_a_store_in_a_missing_directory_fails(quick, capsys):
    code, out, _ = run(["doctor", "--json", "--store", str(quick / "nowhere" / "s.sqlite")], capsys)
    assert code == 1
    disk = [c for n, c in by_name(out).items() if n.startswith("disk for")][0]
    assert disk["status"] == "fail" and "does not exist" in disk["detail"]


def test_serial_ports_listed_with_permissions(quick, monkeypatch):
    ok_port, closed_port = quick / "ttyUSB0", quick / "ttyACM0"
    ok_port.write_text("")
    closed_port.write_text("")
    monkeypatch.setattr(doc, "serial_ports", lambda patterns=(): [str(ok_port), str(closed_port)])
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if str(p) == str(closed_port) else real_access(p, mode))
    checks = {c.name: c for c in doc.check_serial_ports()}
    assert checks[f"serial port {ok_port}"].status == "ok"
    bad = checks[f"serial port {closed_port}"]
    assert bad.status == "fail" and "usermod -aG" in bad.fix


def test_no_serial_port_is_a_warning_not_a_failure(quick):
    checks = doc.check_serial_ports([])
    assert [c.status for c in checks if c.name == "serial ports"] == ["warn"]


def closed_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def rig_file(tmp_path, ws_port: int):
    p = tmp_path / "rig.yaml"
    p.write_text(f"""format: 1
name: lab
backend: real
devices:
  arm:
    plugin: velocity_arm
    options:
      real: {{url: "ws://127.0.0.1:{ws_port}"}}
  ft:
    plugin: ati_netft
    options:
      real: {{host: 127.0.0.1, port: 49152}}
""")
    return p


def test_an_unreachable_host_fails_and_udp_is_said_unprobeable(quick, capsys):
    code, out, _ = run(["doctor", "--json", "--rig", str(rig_file(quick, closed_port()))], capsys)
    assert code == 1
    checks = by_name(out)
    arm = [c for n, c in checks.items() if n.startswith("arm: rosbridge websocket tcp://127.0.0.1:")][0]
    assert arm["status"] == "fail" and "server running" in arm["fix"]
    ft = checks["ft: Net F/T RDT stream udp://127.0.0.1:49152"]
    assert ft["status"] == "warn" and "UDP cannot be probed" in ft["detail"]


def test_a_listening_host_passes(quick, capsys):
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    try:
        code, out, _ = run(["doctor", "--json", "--rig", str(rig_file(quick, srv.getsockname()[1]))], capsys)
    finally:
        srv.close()
    assert code == 0
    arm = [c for n, c in by_name(out).items() if n.startswith("arm: rosbridge")][0]
    assert arm["status"] == "ok"


def test_a_protocol_names_its_rig_and_a_missing_serial_device_fails(quick, capsys):
    p = quick / "p.yaml"
    p.write_text("""format: 1
name: hand
rig:
  name: r
  backend: real
  devices:
    hand: {plugin: pisa_iit_softhand, options: {port: /dev/ttyUSB97}}
method: {plugin: closure_signature}
variables:
  step: {levels: [a]}
phases:
  - {name: p, cross: [step]}
""")
    code, out, _ = run(["doctor", "--json", "--rig", str(p)], capsys)
    assert code == 1
    hand = by_name(out)["hand: SoftHand qbAPI serial line /dev/ttyUSB97"]
    assert hand["status"] == "fail" and hand["detail"] == "does not exist"


def test_a_bad_rig_file_is_one_error_line(quick, capsys):
    p = quick / "rig.yaml"
    p.write_text("format: 1\nname: r\ndevices:\n  arm: {plugin: velocity_arm, options: {real: {url: 'http://x'}}}\n")
    code, _, err = run(["doctor", "--rig", str(p)], capsys)
    assert code == 2 and err.startswith("error:") and "ws:// or wss://" in err
    code, _, err = run(["doctor", "--rig", str(quick / "missing.yaml")], capsys)
    assert code == 2 and err.startswith("error:")


def test_plugins_add_checks_through_the_hook_and_a_failing_hook_is_a_failure(quick):
    import types

    from softlab.hookspecs import hookimpl
    from softlab.plugins import PluginManager

    good, bad = types.ModuleType("doctor_good_plugin"), types.ModuleType("doctor_bad_plugin")

    @hookimpl
    def doctor_checks(rig):
        return [{"name": "licence", "status": "fail", "detail": "expired", "fix": "renew it"},
                {"name": "driver", "status": "ok", "detail": f"rig {rig.name if rig else None}"}]

    good.doctor_checks = doctor_checks
    bad.doctor_checks = hookimpl(specname="doctor_checks")(lambda: 1 / 0)
    pm = PluginManager(extra=[("doctor_good_plugin", good), ("doctor_bad_plugin", bad)])
    checks = {c.name: c for c in doc.run_checks(None, quick / "s.sqlite", pm=pm)}
    assert checks["licence"].status == "fail" and checks["licence"].fix == "renew it"
    assert checks["driver"].status == "ok" and checks["driver"].detail == "rig None"
    broken = checks["plugin doctor_bad_plugin doctor check"]
    assert broken.status == "fail" and "ZeroDivisionError" in broken.detail


def test_a_plugin_that_failed_to_load_is_a_failure(quick):
    from softlab.plugins import PluginManager

    pm = PluginManager()
    pm.failed["lab_gripper"] = "ImportError: No module named 'lab_gripper_driver'"
    checks = {c.name: c for c in doc.run_checks(None, quick / "s.sqlite", pm=pm)}
    assert checks["plugin lab_gripper"].status == "fail" and "lab_gripper_driver" in checks["plugin lab_gripper"].detail

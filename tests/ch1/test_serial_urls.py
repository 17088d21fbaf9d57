"""A protocol cannot write files or open connections through the SoftHand's serial port option.

pyserial's ``spy://loop://?file=PATH`` logging URL passed ``validate`` and
truncated PATH on ``run``; now only serial device paths are accepted, and the
loopback firmware emulator only with ``allow_emulator: true``.
"""

import pytest

from softlab.cli.app import main
from softlab.errors import SoftlabError
from softlab_plugins.hands.pisa_iit_softhand.device import PisaIitSoftHand, QbSoftHand, check_port

PROTOCOL = """format: 1
name: serial_url
rig:
  name: emulated
  backend: real
  devices:
    hand:
      plugin: pisa_iit_softhand
      options: {{port: "{port}", timeout: 0.2{extra}}}
method:
  plugin: closure_signature
variables:
  step: {{levels: [a, b]}}
phases:
  - name: probe
    cross: [step]
    repetitions: 1
"""


def cli(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    out = capsys.readouterr()
    assert "Traceback" not in out.err
    return exc.value.code, out.out, out.err


@pytest.mark.parametrize("command", ["validate", "run"])
def test_spy_url_is_refused_and_writes_nothing(tmp_path, capsys, command):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    proto = tmp_path / "p.yaml"
    proto.write_text(PROTOCOL.format(port=f"spy://loop://?file={victim}", extra=""))
    argv = [command, str(proto)] + (["--store", str(tmp_path / "s.sqlite")] if command == "run" else [])
    code, _, err = cli(argv, capsys)
    assert code == 2
    assert "rig.devices.hand.options.port" in err and "not a serial device" in err
    assert f"{proto}:9:" in err  # file and line
    assert victim.read_text() == "precious\n"


def test_loopback_emulator_needs_the_explicit_option(tmp_path, capsys):
    proto = tmp_path / "p.yaml"
    proto.write_text(PROTOCOL.format(port="socket://127.0.0.1:4000", extra=""))
    code, _, err = cli(["validate", str(proto)], capsys)
    assert code == 2 and "allow_emulator: true" in err
    proto.write_text(PROTOCOL.format(port="socket://127.0.0.1:4000", extra=", allow_emulator: true"))
    code, out, _ = cli(["validate", str(proto)], capsys)
    assert code == 0 and out.startswith("ok")


@pytest.mark.parametrize("port", ["/dev/ttyUSB0", "/dev/ttyACM1", "/dev/serial/by-id/usb-qbrobotics_SoftHand-if00",
                                  "/dev/cu.usbserial-110", "COM3", "com12", r"\\.\COM10"])
def test_device_paths_are_accepted(port):
    assert check_port(port) == port
    assert PisaIitSoftHand.Options(port=port).port == port


@pytest.mark.parametrize("port", [
    "spy://loop://?file=/tmp/x", "loop://", "socket://10.1.2.3:5555", "socket://example.org:80",
    "socket://127.0.0.1:5555?logging=debug", "rfc2217://127.0.0.1:2217", "hwgrep://USB", "alt:///dev/ttyUSB0?class=X",
    "/dev/tty", "/dev/../etc/passwd", "/dev/ttyUSB0/../../etc/passwd", "/etc/passwd", "", "/dev/ttyUSB0\n", "COM0",
    "socket://127.0.0.1:0", "socket://127.0.0.1:70000", "socket://localhost:5555",
])
def test_everything_else_is_refused_even_with_the_emulator_option(port):
    with pytest.raises(ValueError):
        check_port(port, allow_emulator=True)


def test_the_constructor_refuses_too(tmp_path):
    """QbSoftHand is public (scripts): it checks its port itself, before pyserial sees it."""
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    with pytest.raises(SoftlabError, match="refusing the SoftHand port"):  # a configuration error, not a fault
        QbSoftHand(f"spy://loop://?file={victim}", timeout=0.05)
    assert victim.read_text() == "precious\n"
    with pytest.raises(SoftlabError, match="allow_emulator"):
        QbSoftHand("socket://127.0.0.1:1", timeout=0.05)

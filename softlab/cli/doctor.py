"""`softlab doctor [--rig FILE]`: check the environment a session needs and say what to fix.

Checks, each ``ok``, ``warn`` (worth knowing, nothing to fix) or ``fail``
(with what to do): the Python version; every dependency of softlab installed,
importable and at a version its requirement allows; MuJoCo loading and
stepping a one-body model; serial ports (``/dev/ttyUSB*``, ``/dev/ttyACM*``)
and whether this user may open them (the ``dialout`` group); with ``--rig``
(a rig file or a protocol), every link its devices' real backends name
(``DevicePlugin.endpoints``): a TCP connection with a short timeout for TCP
hosts (websockets, HTTP), existence and permissions for serial devices, and a
plain statement that UDP cannot be probed (a datagram has no answer to wait
for unless the device is streaming); and the free disk space where the store
lives (``--store``, ``$SOFTLAB_STORE`` or ``./softlab-store.sqlite``). Plugins
that failed to load are failures; plugins add their own checks through the
``doctor_checks`` hook (softlab.hookspecs). Exit 1 when a check failed, 0
otherwise; ``--json`` prints the checks as JSON.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Optional

import typer

app = typer.Typer(add_completion=False)

MIN_PYTHON = (3, 11)
MIN_FREE_BYTES = 1 << 30  # a long session with streams at 100 Hz writes hundreds of MB
TCP_TIMEOUT_S = 1.0
#: distribution name -> module to import, where they differ
MODULES = {"pyyaml": "yaml", "pyserial": "serial", "pytorch-kinematics": "pytorch_kinematics"}
MUJOCO_XML = "<mujoco><worldbody><body><freejoint/><geom size='0.05'/></body></worldbody></mujoco>"


@dataclass
class Check:
    name: str
    status: str  # "ok", "warn" or "fail"
    detail: str
    fix: str = ""


def check_python(version: tuple = tuple(sys.version_info[:3])) -> Check:
    text = ".".join(str(v) for v in version)
    if tuple(version[:2]) < MIN_PYTHON:
        return Check("python", "fail", f"Python {text}", f"softlab needs Python >= {MIN_PYTHON[0]}.{MIN_PYTHON[1]}: "
                     "make the environment with a newer one (PYTHON=python3.11 bash scripts/setup.sh)")
    return Check("python", "ok", f"Python {text} ({sys.executable})")


def requirements() -> list[str]:
    """softlab's install requirements (no extras), as written in its metadata."""
    from importlib import metadata

    try:
        reqs = metadata.requires("softlab") or []
    except metadata.PackageNotFoundError:
        return []
    return [r for r in reqs if "extra ==" not in r]


def _split(req: str) -> tuple[str, str]:
    import re

    m = re.match(r"\s*([A-Za-z0-9_.\-]+)(\[[^\]]*\])?\s*(.*)", req)
    name, spec = (m.group(1), m.group(3).split(";")[0].strip()) if m else (req, "")
    return name, spec


def check_package(req: str) -> Check:
    """One requirement: installed (its version), within the specifier, importable."""
    import importlib
    from importlib import metadata

    name, spec = _split(req)
    fix = f"pip install '{name}{spec}' (or run bash scripts/setup.sh again)"
    try:
        version = metadata.version(name)
    except metadata.PackageNotFoundError:
        return Check(f"package {name}", "fail", "not installed", fix)
    if spec:
        try:
            from packaging.specifiers import SpecifierSet

            if version not in SpecifierSet(spec):
                return Check(f"package {name}", "fail", f"{version} installed, softlab needs {spec}", fix)
        except ImportError:  # packaging is pip's; without it the version is reported, not compared
            pass
    module = MODULES.get(name.lower(), name.replace("-", "_").lower())
    try:
        importlib.import_module(module)
    except Exception as exc:  # a broken binary raises anything from ImportError to OSError
        return Check(f"package {name}", "fail", f"{version} installed but `import {module}` fails: "
                     f"{type(exc).__name__}: {exc}", fix)
    return Check(f"package {name}", "ok", version + (f" ({spec})" if spec else ""))


def check_mujoco() -> Check:
    try:
        import mujoco

        model = mujoco.MjModel.from_xml_string(MUJOCO_XML)
        data = mujoco.MjData(model)
        mujoco.mj_step(model, data)
    except Exception as exc:
        return Check("mujoco", "fail", f"cannot load and step a one-body model: {type(exc).__name__}: {exc}",
                     "pip install 'mujoco>=3.1' (simulation needs no display; plots and viewers do)")
    return Check("mujoco", "ok", f"MuJoCo {mujoco.__version__} loads and steps a model")


def _groups_of_user() -> set[int]:
    try:
        return set(os.getgroups()) | {os.getegid()}
    except (AttributeError, OSError):
        return set()


def _group_name(gid: int) -> str:
    try:
        import grp

        return grp.getgrgid(gid).gr_name
    except (ImportError, KeyError):
        return str(gid)


def check_serial_path(path: str, what: str = "serial port") -> Check:
    """A serial device: it exists, and this user may read and write it (else: which group to join)."""
    p = Path(path)
    if not p.exists():
        return Check(f"{what} {path}", "fail", "does not exist",
                     "plug the device in (ls /dev/serial/by-id/ lists what is connected) or fix the rig's port")
    if os.access(path, os.R_OK | os.W_OK):
        return Check(f"{what} {path}", "ok", "present, readable and writable")
    try:
        group = _group_name(p.stat().st_gid)
    except OSError:
        group = "dialout"
    return Check(f"{what} {path}", "fail", f"present but this user may not open it (group {group})",
                 f"sudo usermod -aG {group} $USER, then log out and in again")


def serial_ports(patterns=("/dev/ttyUSB*", "/dev/ttyACM*")) -> list[str]:
    import glob

    return sorted(p for pat in patterns for p in glob.glob(pat))


def check_serial_ports(ports: list[str] | None = None) -> list[Check]:
    if sys.platform == "win32":
        return [Check("serial ports", "warn", "not listed on Windows: see the Device Manager for COM ports")]
    ports = serial_ports() if ports is None else ports
    out = []
    try:
        import grp

        dialout = grp.getgrnam("dialout").gr_gid
        member = dialout in _groups_of_user()
        out.append(Check("group dialout", "ok" if member else "warn",
                         "this user is a member" if member else "this user is not a member (serial ports usually "
                         "belong to it)", "" if member else "sudo usermod -aG dialout $USER, then log in again"))
    except (ImportError, KeyError):
        pass
    if not ports:
        out.append(Check("serial ports", "warn", "no /dev/ttyUSB* or /dev/ttyACM* present (no USB serial device "
                         "plugged in; a rig without serial devices needs none)"))
    out.extend(check_serial_path(p) for p in ports)
    return out


def check_tcp(host: str, port: int, what: str, timeout: float = TCP_TIMEOUT_S) -> Check:
    name = f"{what} tcp://{host}:{port}"
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except socket.gaierror as exc:
        return Check(name, "fail", f"cannot resolve {host}: {exc}", "check the host name in the rig file, or the DNS")
    except OSError as exc:
        return Check(name, "fail", f"no connection within {timeout:g} s: {exc}",
                     f"is the device on and its server running? is {host} on this network (ping {host})? "
                     "a firewall in between?")
    return Check(name, "ok", "accepts connections")


def check_endpoint(ep) -> Check:
    if ep.kind == "tcp":
        return check_tcp(ep.address, ep.port, ep.what)
    if ep.kind == "udp":
        return Check(f"{ep.what} udp://{ep.address}:{ep.port}", "warn",
                     "UDP cannot be probed: a datagram gets no answer unless the device streams; the first "
                     "trial's read will tell (no record in time is a stale fault)")
    if ep.kind == "serial":
        return check_serial_path(ep.address, ep.what)
    return Check(f"{ep.what} {ep.address}", "warn", f"unknown link kind {ep.kind!r}: not checked")


def check_plugins(pm) -> list[Check]:
    """Every plugin that failed to import is a failure (its devices and methods are missing)."""
    out = [Check(f"plugin {name}", "fail", f"failed to load: {err}",
                 "fix or uninstall the plugin package (softlab plugins lists what loaded)")
           for name, err in sorted(pm.failed.items())]
    return out or [Check("plugins", "ok", f"{len(pm.all())} classes registered, none failed to load")]


def plugin_checks(pm, rig) -> list[Check]:
    """The checks plugins add through the ``doctor_checks`` hook (softlab.hookspecs)."""
    out = []
    try:
        impls = pm.hook.doctor_checks.get_hookimpls()
    except Exception:
        return out
    for impl in impls:
        try:
            result = impl.function(**({"rig": rig} if "rig" in impl.argnames else {}))
            for item in result or []:
                status = item.get("status")
                if status not in ("ok", "warn", "fail"):
                    raise ValueError(f"status {status!r} is not ok, warn or fail")
                out.append(Check(str(item["name"]), status, str(item.get("detail", "")), str(item.get("fix", ""))))
        except Exception as exc:  # a plugin's bug is a finding, not a crash of the doctor
            out.append(Check(f"plugin {impl.plugin_name} doctor check", "fail", f"{type(exc).__name__}: {exc}",
                             "report it to the plugin's authors"))
    return out


def load_rig(path: Path, pm):
    """The Rig and its devices' validated options of a rig file or a protocol; SoftlabError on a bad file."""
    from softlab.errors import ProtocolError
    from softlab.protocol import yamlsrc
    from softlab.protocol.loader import check_rig_text, is_rig_document, load_protocol

    text = yamlsrc.read_text(path)
    if is_rig_document(text):
        rig, problems = check_rig_text(text, path=path, pm=pm, backend="real")
        if problems or rig is None:
            raise ProtocolError(problems)
        options = {role: None for role in rig.devices}
    else:
        loaded = load_protocol(path, pm=pm, backend="real")
        rig, options = loaded.rig, loaded.device_options
    return rig, options


def rig_endpoints(rig, options: dict, pm) -> list:
    """[(role, Endpoint)] of a rig's devices (``DevicePlugin.endpoints``)."""
    out = []
    for role, spec in rig.devices.items():
        cls = pm.find_device(spec.plugin).cls
        opts = options.get(role) or cls.options_from(spec.options)
        endpoints = getattr(cls, "endpoints", None)
        for ep in (endpoints(opts) if callable(endpoints) else []):
            out.append((role, ep))
    return out


def check_rig(rig, options: dict, pm) -> list[Check]:
    endpoints = rig_endpoints(rig, options, pm)
    if not endpoints:
        return [Check(f"rig {rig.name}", "ok", "its devices name no links to check")]
    out = []
    for role, ep in endpoints:
        c = check_endpoint(ep)
        c.name = f"{role}: {c.name}"
        out.append(c)
    return out


def check_disk(store: Path, need: int = MIN_FREE_BYTES) -> Check:
    where = store.parent if str(store.parent) else Path(".")
    probe = where
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    try:
        free = shutil.disk_usage(probe).free
    except OSError as exc:
        return Check(f"disk for {store}", "fail", f"cannot read the free space of {probe}: {exc}",
                     "give --store a path on a mounted, readable file system")
    text = f"{free / 2**30:.1f} GiB free in {probe}"
    if not where.exists():
        return Check(f"disk for {store}", "fail", f"{where} does not exist ({text})",
                     f"mkdir -p {where}, or give --store a path in an existing directory")
    if not os.access(where, os.W_OK):
        return Check(f"disk for {store}", "fail", f"{where} is not writable ({text})",
                     "give --store (or SOFTLAB_STORE) a path in a directory you can write")
    if free < need:
        return Check(f"disk for {store}", "fail", f"{text}, less than {need / 2**30:.1f} GiB",
                     "free some space, or put the store elsewhere with --store / SOFTLAB_STORE")
    return Check(f"disk for {store}", "ok", text)


def run_checks(rig_file: Path | None, store: Path, pm=None) -> list[Check]:
    from softlab.plugins import PluginManager

    checks = [check_python()]
    checks += [check_package(r) for r in requirements()] or [
        Check("packages", "fail", "softlab's metadata is not installed", "pip install -e . (bash scripts/setup.sh)")]
    checks.append(check_mujoco())
    pm = pm if pm is not None else PluginManager()
    checks += check_plugins(pm)
    checks += check_serial_ports()
    rig = None
    if rig_file is not None:
        rig, options = load_rig(rig_file, pm)
        checks += check_rig(rig, options, pm)
    checks += plugin_checks(pm, rig)
    checks.append(check_disk(store))
    return checks


@app.command()
def doctor(
    rig: Optional[Path] = typer.Option(None, "--rig", help="a rig file or a protocol: check the links of its devices"),
    store: Optional[Path] = typer.Option(None, "--store", help="store file whose disk to check (default "
                                         "$SOFTLAB_STORE or ./softlab-store.sqlite)"),
    as_json: bool = typer.Option(False, "--json", help="print the checks as JSON"),
) -> None:
    """Check Python, packages, MuJoCo, serial ports, a rig's hosts and the store's disk; say what to fix."""
    from softlab.store.read import store_path

    checks = run_checks(rig, store_path(store))
    failed = [c for c in checks if c.status == "fail"]
    if as_json:
        typer.echo(json.dumps({"ok": not failed, "checks": [asdict(c) for c in checks]}, indent=2))
    else:
        for c in checks:
            mark = {"ok": "ok  ", "warn": "warn", "fail": "FAIL"}[c.status]
            typer.echo(f"{mark}  {c.name}: {c.detail}")
            if c.fix:
                typer.echo(f"      fix: {c.fix}")
        typer.echo(f"{len(failed)} problem{'s' if len(failed) != 1 else ''} to fix" if failed else "all checks passed")
    raise typer.Exit(1 if failed else 0)

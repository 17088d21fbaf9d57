"""Rehearsal servers on loopback for the ch. 4 real rig: `softlab sim rosbridge` and `softlab sim netft`.

``softlab sim rosbridge --port 9090`` is a rosbridge v2 server whose robot
integrates the twists it is sent and publishes its pose (PoseStamped) to
subscribers; ``softlab sim netft --port 49152 --http-port 8080 --pose-from
ws://127.0.0.1:9090`` is a Net F/T that streams RDT records of a spring
contact with a virtual operator, reading the plate's pose from that rosbridge
server. With the rig's real options pointing at them (``url``, ``pose_topic``,
``host``, ``port``, ``http_port``), ``softlab run PROTOCOL --backend real``
rehearses a real session. Both print one line with their addresses and serve
until Ctrl-C, SIGTERM or ``--duration``. The model and its assumptions:
rehearsal.py and docs/ch4_cooperative_grasping.md.
"""

from __future__ import annotations

import math
import signal
import sys
import threading

import typer

from softlab.errors import SoftlabError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    rich_markup_mode=None,
    help="Loopback rehearsal servers of the ch. 4 real rig (rosbridge v2, ATI Net F/T RDT + netftapi2.xml).",
)

_LOOPBACK = ("127.0.0.1", "localhost", "::1")


def _host(host: str) -> str:
    # rehearsal servers accept commands from anyone who reaches them: loopback only
    if host not in _LOOPBACK:
        raise SoftlabError(f"--host {host!r}: the rehearsal servers listen on loopback only",
                           hint="use 127.0.0.1 (the default)")
    return "127.0.0.1" if host == "localhost" else host


def _port(name: str, value: int, allow_zero: bool = True) -> int:
    if not (0 if allow_zero else 1) <= value <= 65535:
        raise SoftlabError(f"{name} {value} is not a port (1..65535{', or 0 for any free port' if allow_zero else ''})")
    return value


def _positive(name: str, value: float, upper: float) -> float:
    if not math.isfinite(value) or not 0 < value <= upper:
        raise SoftlabError(f"{name} {value} must be a finite number in (0, {upper:g}]")
    return value


def _vector(name: str, text: str, n: int, bound: float) -> list[float]:
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        values = []
    if len(values) != n or not all(math.isfinite(v) and abs(v) <= bound for v in values):
        raise SoftlabError(f"{name} {text!r} must be {n} comma-separated finite numbers within ±{bound:g}",
                           hint=f"e.g. {name} " + ",".join(["0"] * n))
    return values


def _serve(duration: float | None, closers: list) -> None:
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    try:
        done.wait(duration)
    except KeyboardInterrupt:
        pass
    finally:
        for close in closers:
            try:
                close()
            except Exception:
                pass


@app.command()
def rosbridge(
    port: int = typer.Option(9090, help="websocket port (0: any free port)"),
    host: str = typer.Option("127.0.0.1", help="loopback address to listen on"),
    pose_rate_hz: float = typer.Option(100.0, "--pose-rate", help="Hz, pose publishing rate to subscribers"),
    command_timeout_s: float = typer.Option(0.1, "--command-timeout", help="s without a twist before the arm stops"),
    start: str = typer.Option("0,0,0", help="m, the arm's starting position x,y,z (base frame)"),
    frame_id: str = typer.Option("base", help="frame_id of the published poses"),
    duration: float = typer.Option(None, help="s, stop after this long (default: until Ctrl-C or SIGTERM)"),
) -> None:
    """A rosbridge v2 server with a rehearsal arm: twists in (any TwistStamped topic), PoseStamped out."""
    from .rehearsal import ArmModel, RosbridgeServer

    _port("--port", port)
    _positive("--pose-rate", pose_rate_hz, 1000.0)
    _positive("--command-timeout", command_timeout_s, 10.0)
    if duration is not None:
        _positive("--duration", duration, 1e7)
    arm = ArmModel(_vector("--start", start, 3, 100.0), command_timeout_s=command_timeout_s)
    try:
        srv = RosbridgeServer(_host(host), port, arm=arm, pose_rate_hz=pose_rate_hz, frame_id=frame_id)
    except OSError as exc:
        raise SoftlabError(f"cannot listen on {host}:{port}: {exc}", hint="pick another --port") from None
    typer.echo(f"rosbridge: ws://{host}:{srv.port} (twists in, poses out at {pose_rate_hz:g} Hz)")
    sys.stdout.flush()
    _serve(duration, [srv.close])


@app.command()
def netft(
    port: int = typer.Option(49152, help="RDT UDP port (0: any free port)"),
    http_port: int = typer.Option(8080, "--http-port", help="port of http://HOST:PORT/netftapi2.xml (0: any free)"),
    host: str = typer.Option("127.0.0.1", help="loopback address to listen on"),
    pose_from: str = typer.Option(None, "--pose-from", help="ws:// URL of a rosbridge server publishing the plate pose"),
    pose_topic: str = typer.Option("/ee_pose", "--pose-topic", help="PoseStamped topic of the plate"),
    wrench: str = typer.Option("0,0,0,0,0,0", help="N, N·m: the constant load when there is no --pose-from"),
    displacement: str = typer.Option("0.5,0,0", help="m, where the operator carries the box (base frame)"),
    speed: float = typer.Option(0.05, help="m/s, the operator's mean speed"),
    normal: str = typer.Option("0,0,1", help="the contact normal in the plate frame (the method's `normal`)"),
    k_n: float = typer.Option(600.0, "--k-n", help="N/m, normal contact stiffness"),
    k_t: float = typer.Option(1000.0, "--k-t", help="N/m, tangential drag stiffness"),
    cpf: float = typer.Option(1e6, help="counts per N (cfgcpf)"),
    cpt: float = typer.Option(1e6, help="counts per N·m (cfgcpt)"),
    rate_hz: float = typer.Option(1000.0, "--rate", help="Hz, RDT records per second"),
    noise: float = typer.Option(0.02, help="N rms white noise per force channel"),
    seed: int = typer.Option(0, help="noise seed"),
    duration: float = typer.Option(None, help="s, stop after this long (default: until Ctrl-C or SIGTERM)"),
) -> None:
    """An ATI Net F/T: RDT records over UDP and its calibration XML over HTTP; a spring contact with an operator."""
    from softlab_plugins.rosbridge import check_ros_name, check_ws_url
    from .rehearsal import CalibrationServer, ContactRehearsal, PoseSubscriber, RdtSimulator

    _port("--port", port)
    _port("--http-port", http_port)
    for name, v, up in (("--speed", speed, 10.0), ("--k-n", k_n, 1e7), ("--k-t", k_t, 1e7), ("--cpf", cpf, 1e12),
                        ("--cpt", cpt, 1e12), ("--rate", rate_hz, 10000.0)):
        _positive(name, v, up)
    if not math.isfinite(noise) or not 0 <= noise <= 100:
        raise SoftlabError(f"--noise {noise} must be a finite number in [0, 100]")
    if duration is not None:
        _positive("--duration", duration, 1e7)
    if not 0 <= seed < 2**63:
        raise SoftlabError(f"--seed {seed} must be in [0, 2**63)")
    n = _vector("--normal", normal, 3, 1e3)
    if math.hypot(*n) < 1e-9:
        raise SoftlabError(f"--normal {normal!r} has no direction")
    d = _vector("--displacement", displacement, 3, 100.0)
    host = _host(host)
    closers: list = []
    contact = None
    try:
        if pose_from:
            try:
                check_ws_url(pose_from)
                check_ros_name(pose_topic)
            except ValueError as exc:
                raise SoftlabError(str(exc)) from None
            try:
                sub = PoseSubscriber(pose_from, pose_topic)
            except Exception as exc:
                raise SoftlabError(f"cannot reach rosbridge at {pose_from}: {exc}",
                                   hint="start `softlab sim rosbridge` first") from None
            closers.append(sub.close)
            contact = ContactRehearsal(sub.pose, normal=n, displacement=d, speed=speed, k_n=k_n, k_t=k_t,
                                       noise=noise, seed=seed)
            source, on_command = contact.wrench, contact.on_command
        else:
            w = _vector("--wrench", wrench, 6, 1e4)
            source, on_command = (lambda: w), None
        try:
            rdt = RdtSimulator(host=host, port=port, cpf=cpf, cpt=cpt, max_records=None, rate_hz=rate_hz,
                               source=source, on_command=on_command)
            closers.append(rdt.close)
            http = CalibrationServer(cpf, cpt, host=host, port=http_port)
            closers.append(http.close)
        except OSError as exc:
            raise SoftlabError(f"cannot listen on {host}: {exc}", hint="pick other ports") from None
    except BaseException:
        for close in reversed(closers):
            close()
        raise
    what = f"a spring contact, the plate pose from {pose_topic} at {pose_from}" if contact else f"the constant load {wrench}"
    typer.echo(f"netft: RDT udp://{host}:{rdt.port}, calibration http://{host}:{http.port}/netftapi2.xml ({what})")
    sys.stdout.flush()
    _serve(duration, list(reversed(closers)))

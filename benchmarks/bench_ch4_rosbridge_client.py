"""The ch. 4 rosbridge client beside roslibpy: import time, publish throughput, pose latency, side by side.

softlab's ``velocity_arm`` real backend speaks rosbridge v2 itself (JSON ops
over ``websockets``' sync client); roslibpy, the maintained rosbridge client,
runs on autobahn + twisted. This measures both against the loopback rehearsal
server (``rehearsal.RosbridgeServer``) in one process:

- import: a fresh interpreter importing ``websockets.sync.client`` vs
  ``roslibpy`` (median of ``--imports`` runs);
- publish: ``--messages`` TwistStamped publishes as fast as the client sends
  them, until the server has received them all (messages per second);
- latency: the server publishes a PoseStamped, the time until the client has
  taken it (median and 99th percentile of ``--poses`` samples).

roslibpy is not a softlab dependency: install it apart, e.g.
``pip install --target DIR roslibpy``, and pass ``--roslibpy-path DIR`` (it is
appended to sys.path, after the project's packages). Without it only
softlab's client is measured.

    python benchmarks/bench_ch4_rosbridge_client.py --roslibpy-path DIR
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time


CONNECT = {
    "softlab": "from websockets.sync.client import connect\nws = connect('ws://127.0.0.1:{port}')\n",
    "twisted": "import roslibpy\nros = roslibpy.Ros(host='127.0.0.1', port={port})\nros.run(timeout=10)\n",
    "asyncio": ("import roslibpy\nros = roslibpy.Ros(host='127.0.0.1', port={port}, transport='asyncio')\n"
                "ros.run(timeout=10)\n"),
}


def connect_time(client: str, port: int, extra_path: str | None, runs: int) -> float:
    """Median seconds from a fresh interpreter's first import to a connected client."""
    code = ("import os, sys, time\n"
            + (f"sys.path.append({extra_path!r})\n" if extra_path else "")
            + "t = time.perf_counter()\n" + CONNECT[client].format(port=port)
            + "print(time.perf_counter() - t, flush=True)\nos._exit(0)\n")
    out = [float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
           for _ in range(runs)]
    return statistics.median(out)


def reconnects(transport: str, port: int) -> bool:
    """Whether a second Ros().run() works in the process after the first was terminated (softlab opens a rig per run)."""
    import roslibpy

    for _ in range(2):
        ros = roslibpy.Ros(host="127.0.0.1", port=port, transport=transport)
        try:
            ros.run(timeout=3)
        except Exception:
            return False
        finally:
            ros.terminate()
    return True


def wait_for(cond, cap: float = 60.0) -> None:
    end = time.monotonic() + cap
    while not cond():
        if time.monotonic() > end:
            raise SystemExit("timed out waiting for the server")
        time.sleep(0.0005)


POSE = {"header": {}, "pose": {"position": {"x": 0.1, "y": 0.2, "z": 0.3},
                               "orientation": {"w": 1.0, "x": 0.0, "y": 0.0, "z": 0.0}}}


def bench_softlab(n_msgs: int, n_poses: int) -> tuple[float, list[float]]:
    import numpy as np

    from softlab_plugins.arms.velocity_arm import RosbridgeArmOptions, RosbridgeVelocityArm
    from softlab_plugins.methods.cooperative_grasp.rehearsal import RosbridgeServer

    srv = RosbridgeServer()
    # republishing at 1 Hz: the measured sends are the benchmark's, not the background thread's
    arm = RosbridgeVelocityArm(RosbridgeArmOptions(url=f"ws://127.0.0.1:{srv.port}", pose_topic="/ee_pose",
                                                   publish_rate_hz=1, pose_timeout_s=60))
    try:
        wait_for(lambda: len(srv.ops) >= 2)
        twist = np.array([0.01, -0.02, 0.03, 0.1, 0.0, -0.2])
        base = len(srv.publishes())
        t0 = time.perf_counter()
        for _ in range(n_msgs):
            arm._publish(twist)  # the send path of the republishing thread
        wait_for(lambda: len(srv.publishes()) - base >= n_msgs)
        rate = n_msgs / (time.perf_counter() - t0)
        lat = []
        for _ in range(n_poses):
            t = time.monotonic()
            srv.publish("/ee_pose", POSE)
            wait_for(lambda: arm._pose_stamp is not None and arm._pose_stamp >= t)
            lat.append(arm._pose_stamp - t)
        return rate, lat
    finally:
        arm.close()
        srv.close()


def bench_roslibpy(n_msgs: int, n_poses: int, transport: str) -> tuple[float, list[float]]:
    import roslibpy

    from softlab_plugins.rosbridge import twist_message
    from softlab_plugins.methods.cooperative_grasp.rehearsal import RosbridgeServer

    srv = RosbridgeServer()
    ros = roslibpy.Ros(host="127.0.0.1", port=srv.port, transport=transport)
    ros.run(timeout=10)
    try:
        topic = roslibpy.Topic(ros, "/servo_node/delta_twist_cmds", "geometry_msgs/TwistStamped")
        topic.advertise()
        got: list[float] = []
        sub = roslibpy.Topic(ros, "/ee_pose", "geometry_msgs/PoseStamped")
        sub.subscribe(lambda msg: got.append(time.monotonic()))
        wait_for(lambda: any(o.get("op") == "subscribe" for o in srv.ops) and
                 any(o.get("op") == "advertise" for o in srv.ops))
        msg = twist_message([0.01, -0.02, 0.03, 0.1, 0.0, -0.2], "base", time.time())
        base = len(srv.publishes())
        t0 = time.perf_counter()
        for _ in range(n_msgs):
            topic.publish(roslibpy.Message(msg))
        wait_for(lambda: len(srv.publishes()) - base >= n_msgs)
        rate = n_msgs / (time.perf_counter() - t0)
        lat = []
        for _ in range(n_poses):
            n = len(got)
            t = time.monotonic()
            srv.publish("/ee_pose", POSE)
            wait_for(lambda: len(got) > n)
            lat.append(got[n] - t)
        return rate, lat
    finally:
        ros.terminate()
        srv.close()


def measure(client: str, a) -> dict:
    """One client's figures, in this process (roslibpy binds one transport per process)."""
    from softlab_plugins.methods.cooperative_grasp.rehearsal import RosbridgeServer

    srv = RosbridgeServer()
    try:
        conn = connect_time(client, srv.port, a.roslibpy_path, a.imports)
        again = True if client == "softlab" else reconnects(client, srv.port)
    finally:
        srv.close()
    if client == "softlab":
        rate, lat = bench_softlab(a.messages, a.poses)
    elif client == "asyncio" or again:
        rate, lat = bench_roslibpy(a.messages, a.poses, client)
    else:  # twisted: the reactor that reconnects() stopped cannot run again here; measure in a fresh process
        out = subprocess.run([sys.executable, __file__, "--client", client, "--no-reconnect", *_args(a)],
                             capture_output=True, text=True, check=True).stdout
        return {**json.loads(out), "connect": conn, "reconnect": again}
    return {"connect": conn, "reconnect": again, "rate": rate, "latency": lat}


def _args(a) -> list[str]:
    out = ["--messages", str(a.messages), "--poses", str(a.poses), "--imports", str(a.imports)]
    return out + (["--roslibpy-path", a.roslibpy_path] if a.roslibpy_path else [])


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--roslibpy-path", help="a directory holding roslibpy and its dependencies (pip --target)")
    ap.add_argument("--messages", type=int, default=5000, help="publishes per client")
    ap.add_argument("--poses", type=int, default=300, help="pose latency samples per client")
    ap.add_argument("--imports", type=int, default=5, help="fresh interpreters per connect-time figure")
    ap.add_argument("--client", choices=["softlab", "asyncio", "twisted"], help=argparse.SUPPRESS)
    ap.add_argument("--no-reconnect", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.roslibpy_path:
        sys.path.append(a.roslibpy_path)
    if a.client:  # a child: one client's rate and latency as JSON
        if a.no_reconnect:
            rate, lat = bench_roslibpy(a.messages, a.poses, a.client)
            print(json.dumps({"rate": rate, "latency": lat}))
        else:
            print(json.dumps(measure(a.client, a)))
        return
    try:
        import roslibpy  # noqa: F401

        have = True
    except ImportError:
        have = False
        print("roslibpy not importable: only softlab's client is measured (see --roslibpy-path)")
    cols = ["softlab"] + (["asyncio", "twisted"] if have else [])
    res = {c: json.loads(subprocess.run([sys.executable, __file__, "--client", c, *_args(a)], capture_output=True,
                                        text=True, check=True).stdout) for c in cols}

    def ms(v: float) -> str:
        return f"{v * 1e3:.2f} ms"

    q = statistics.quantiles
    names = {"softlab": "softlab (websockets)", "asyncio": "roslibpy asyncio", "twisted": "roslibpy twisted"}
    print(f"{'':24}" + "".join(f"{names[c]:>22}" for c in cols) + ("   vs softlab" if have else ""))

    def row(label, vals, fmt, ratio=None):
        line = f"{label:24}" + "".join(f"{fmt(v):>22}" for v in vals)
        if have and ratio:
            line += "   " + " ".join(f"{ratio(vals[0], v):.2f}x" for v in vals[1:])
        print(line)

    row("import + connect", [res[c]["connect"] for c in cols], ms, lambda s0, v: v / s0)
    row("publish (msg/s)", [res[c]["rate"] for c in cols], lambda v: f"{v:.0f}", lambda s0, v: s0 / v)
    row("pose latency median", [statistics.median(res[c]["latency"]) for c in cols], ms, lambda s0, v: v / s0)
    row("pose latency p99", [q(res[c]["latency"], n=100)[98] for c in cols], ms, lambda s0, v: v / s0)
    row("reconnect in-process", [res[c]["reconnect"] for c in cols], lambda v: "yes" if v else "NO")
    if have:
        print("vs softlab: their time over softlab's (connect, latency), softlab's rate over theirs (publish)")


if __name__ == "__main__":
    main()

"""Loopback stand-ins for the real arms behind rosbridge: an Intera Sawyer and a MoveIt iiwa.

Both extend the ch. 4 loopback rosbridge server (records every op) with a
robot: joint states published at ``rate_hz`` to whoever subscribed to the
joint topic. The Sawyer follows each POSITION_MODE joint command at once;
the MoveIt stand-in answers ``/compute_cartesian_path`` with the arm's own IK
along the straight line (the fraction it reached) and plays an
``/execute_trajectory`` goal in real time, then publishes its result
(SUCCEEDED, or PREEMPTED after a cancel).
"""

from __future__ import annotations

import json
import threading
import time

import numpy as np

from softlab_plugins.arms.cartesian import slerp
from softlab_plugins.arms.chain import Chain, load_spec, mat_to_quat, transform
from softlab_plugins.methods.cooperative_grasp.rehearsal import RosbridgeServer


class LoopbackArm(RosbridgeServer):
    def __init__(self, arm: str, q0, joint_topic: str, names: list[str], rate_hz: float = 200.0):
        self.chain = Chain(load_spec(arm))  # base frame = planning frame, flange = link_name
        self.q = np.array(q0, float)
        self.joint_topic, self.names = joint_topic, list(names)
        self.silent = False  # True: stop publishing joint states (a stale link)
        self.extra_names: list[str] = []
        super().__init__()
        self._jstop = threading.Event()
        self._jthread = threading.Thread(target=self._joint_states, args=(1.0 / rate_hz,), daemon=True)
        self._jthread.start()

    def subscribers(self, topic: str) -> list:
        with self._lock:
            return [ws for ws, subs in self.subscriptions.items() if topic in subs]

    def send_to(self, topic: str, msg: dict) -> None:
        for ws in self.subscribers(topic):
            try:
                ws.send(json.dumps({"op": "publish", "topic": topic, "msg": msg}))
            except Exception:
                pass

    def joint_state(self) -> dict:
        return {"header": {}, "name": self.extra_names + self.names,
                "position": [0.0] * len(self.extra_names) + [float(x) for x in self.q],
                "velocity": [], "effort": []}

    def _joint_states(self, period: float) -> None:
        while not self._jstop.wait(period):
            if not self.silent:
                self.send_to(self.joint_topic, self.joint_state())

    def _take(self, ws, op: dict) -> None:
        if op.get("op") == "call_service":
            self.on_service(ws, op)
            return
        super()._take(ws, op)
        if op.get("op") == "publish":
            self.on_publish(op.get("topic"), op.get("msg"))

    def on_service(self, ws, op: dict) -> None:
        self._status(ws, f"no service {op.get('service')}", op.get("id"))

    def on_publish(self, topic, msg) -> None:
        pass

    def close(self) -> None:
        self._jstop.set()
        self._jthread.join(2)
        super().close()


class LoopbackSawyer(LoopbackArm):
    def __init__(self, q0, **kw):
        spec = load_spec("sawyer")
        super().__init__("sawyer", q0, "/robot/joint_states", spec.names, **kw)
        self.extra_names = ["head_pan"]  # Intera's joint states carry the head too
        self.commands: list[np.ndarray] = []
        self.follow = True  # False: the arm is e-stopped (takes commands, does not move)

    def on_publish(self, topic, msg) -> None:
        if topic == "/robot/limb/right/joint_command" and msg.get("mode") == 1 and msg.get("names") == self.names:
            q = np.array(msg["position"], float)
            self.commands.append(q)
            if self.follow:
                self.q = q


class LoopbackMoveIt(LoopbackArm):
    def __init__(self, q0, *, reach_limit: float = 1.0, **kw):
        spec = load_spec("lbr_iiwa14")
        super().__init__("lbr_iiwa14", q0, "/iiwa/joint_states", spec.names, **kw)
        self.reach_limit = reach_limit  # the fraction of every path MoveIt "finds" at most (a blocked path)
        self.requests: list[dict] = []
        self.goals: list[dict] = []
        self.cancels: list[dict] = []
        self.end_status = 3  # what a goal that plays to its end reports (4: ABORTED)
        self._play: threading.Thread | None = None
        self._cancel = threading.Event()

    def on_service(self, ws, op: dict) -> None:
        if op.get("service") != "/compute_cartesian_path":
            return super().on_service(ws, op)
        a = op["args"]
        self.requests.append(a)
        q = np.array(a["start_state"]["joint_state"]["position"], float)
        T0 = self.chain.fk(q)
        wp = a["waypoints"][-1]
        p1 = np.array([wp["position"][k] for k in "xyz"])
        q1 = np.array([wp["orientation"][k] for k in "wxyz"])
        p0, q0 = T0[:3, 3], mat_to_quat(T0[:3, :3])
        n = max(2, int(np.ceil(np.linalg.norm(p1 - p0) / a["max_step"])))
        points, reached = [], 0.0
        for i in range(n + 1):
            s = i / n
            if s > self.reach_limit + 1e-12:
                break
            sol, _ = self.chain.ik(transform(p0 + s * (p1 - p0), slerp(q0, q1, s)), q, restarts=0)
            if sol is None:
                break
            q, reached = sol, s
            points.append({"positions": q.tolist(), "velocities": [], "accelerations": [], "effort": [],
                           "time_from_start": {"secs": i, "nsecs": 0}})
        values = {"start_state": a["start_state"], "fraction": reached, "error_code": {"val": 1},
                  "solution": {"joint_trajectory": {"header": {}, "joint_names": self.names, "points": points}}}
        ws.send(json.dumps({"op": "service_response", "service": op["service"], "id": op.get("id"),
                            "values": values, "result": True}))

    def on_publish(self, topic, msg) -> None:
        if topic == "/execute_trajectory/goal":
            self.goals.append(msg)
            self._cancel.clear()
            self._play = threading.Thread(target=self._execute, args=(msg,), daemon=True)
            self._play.start()
        elif topic == "/execute_trajectory/cancel":
            self.cancels.append(msg)
            self._cancel.set()

    def _execute(self, goal: dict) -> None:
        jt = goal["goal"]["trajectory"]["joint_trajectory"]
        Q = np.array([p["positions"] for p in jt["points"]])
        t = np.array([p["time_from_start"]["secs"] + 1e-9 * p["time_from_start"]["nsecs"] for p in jt["points"]])
        t0 = time.monotonic()
        status = self.end_status
        while True:
            now = time.monotonic() - t0
            if self._cancel.is_set():
                status = 2
                break
            self.q = np.array([np.interp(now, t, Q[:, i]) for i in range(Q.shape[1])])
            if now >= t[-1]:
                break
            time.sleep(0.002)
        self.send_to("/execute_trajectory/result", {"header": {}, "status": {
            "goal_id": goal["goal_id"], "status": status, "text": ""}, "result": {"error_code": {"val": 1}}})

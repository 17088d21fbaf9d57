"""The touchscreen's `real` backend: a participant's phone or tablet showing the capture page.

``present`` puts the trial's canvas on the page (``server.CaptureServer``):
for a word the box (thesis §5.4.1, "CIAO"), for a figure the displaced copy
of Fig. 5.6 (the figure above with its blue start dot, the white start
circle ``offset`` below it, the finger moving in the lower area and its trace
drawn on the figure). The page receives only geometry: no figure, posture or
level names, no metrics. ``poll`` returns the samples the page streamed
since the last poll, their page times put on the run's clock; ``done`` is
the participant's "Done".

A lost connection: the page reconnects by itself and resends what was not
acknowledged, so a trial resumes where it was; when a page connected during
the trial stays away longer than ``reconnect_s``, ``poll`` raises DeviceFault and
the protocol's ``faults.policy`` decides (retry the trial, skip it — marked
failed — pause, or abort). A trial shown while no page is connected waits
for one (the method's ``timeout_s`` bounds it): the retried trial, or the
next, is there when the page comes back. ``events`` hands the connection's events
("page-connected", "page-lost", and "page-refused" for a trial's first refused message) to the method,
which records them.

Where the page is: ``url`` (with the token in ``--lan`` mode), printed when
the rig is built and written to ``url_file`` when one is set.
"""

from __future__ import annotations

import secrets
import sys
import time
from pathlib import Path
from typing import Any

from softlab.errors import DeviceFault, SoftlabError

#: points of a figure's path sent to the page: one every this many px is finer than the drawn line
VIEW_STEP_PX = 1.5


def lan_address() -> str:
    """This machine's address on the LAN: the source address of a route outward (no packet is sent)."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.1", 9))  # TEST-NET-1: any routable address does; UDP connect sends nothing
            return s.getsockname()[0]
        except OSError:
            return "127.0.0.1"


def task_view(task: dict, width_px: float, height_px: float) -> dict:
    """What the page draws for a trial: geometry only (kind, path points, box, offset, lower area)."""
    import numpy as np

    from softlab_plugins.methods.fingerpen.figures import figure

    fig = figure(task["figure"])
    if fig.kind == "word":
        return {"kind": "word", "strokes": [], "box": [float(v) for v in fig.box], "offset": [0.0, 0.0],
                "area": [0.0, 0.0, width_px, height_px]}
    dx, dy = (float(v) for v in task.get("offset", (0.0, 0.0)))
    strokes = []
    for s in fig.strokes:
        s = np.asarray(s, float)
        seg = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(s, axis=0), axis=1))]
        keep = np.unique(np.r_[np.searchsorted(seg, np.arange(0.0, seg[-1], VIEW_STEP_PX)), len(s) - 1])
        strokes.append(np.round(s[keep], 2).tolist())
    pts = np.concatenate([np.asarray(s, float) for s in fig.strokes])
    lo, hi = pts.min(0) + (dx, dy) - 30.0, pts.max(0) + (dx, dy) + 30.0
    lo, hi = np.maximum(lo, 0.0), np.minimum(hi, (width_px, height_px))
    return {"kind": "trace", "strokes": strokes, "box": None, "offset": [dx, dy],
            "area": [float(lo[0]), float(lo[1]), float(hi[0] - lo[0]), float(hi[1] - lo[1])]}


class RealTouchscreen:
    """The capture page in a participant's browser (see the module docstring)."""

    COMMANDS = {"present": None}
    QUERIES = ("done", "events")
    #: the method asks the operator before each trial is shown (the page is a person's, not a script's)
    operator_paced = True

    def __init__(self, options: Any, role: str = "screen"):
        from softlab_plugins.sensors.touchscreen.server import CaptureServer

        self.options = options
        self.role = role
        host = options.host
        token = None
        ctx = None
        if options.lan:
            from softlab_plugins.sensors.touchscreen import tls

            host = options.lan_host or lan_address()
            token = secrets.token_urlsafe(18)
            if options.cert_file or options.key_file:
                if not (options.cert_file and options.key_file):
                    raise SoftlabError("the touchscreen's cert_file and key_file go together",
                                       hint="give both, or neither to have a certificate made")
                cert, key = Path(options.cert_file).expanduser(), Path(options.key_file).expanduser()
            else:
                cert, key = tls.self_signed(Path(options.cert_dir).expanduser() if options.cert_dir
                                            else tls.default_cert_dir(), host)
            ctx = tls.server_context(cert, key)
        try:
            self.server = CaptureServer(host=host, port=options.port, token=token, ssl=ctx,
                                        width_px=options.width_px, height_px=options.height_px)
        except OSError as exc:
            raise SoftlabError(f"the capture page cannot listen on {host}:{options.port}: {exc.strerror or exc}",
                               hint="choose another port (port: 0 takes any free one)") from None
        self.url = self.server.url
        if options.url_file:
            try:
                Path(options.url_file).expanduser().write_text(self.url + "\n")
            except OSError as exc:
                self.server.close()
                raise SoftlabError(f"cannot write the page's address to url_file {options.url_file}: "
                                   f"{exc.strerror or exc}",
                                   hint="give a writable path, or leave url_file out") from None
        if options.announce:
            sys.stderr.write(f"touchscreen '{role}': the participant's page is {self.url}\n")
        self._nominal = {"width_px": float(options.width_px), "height_px": float(options.height_px),
                         "device_pixel_ratio": float(options.device_pixel_ratio), "pointer_type": "touch",
                         "backend": "real"}
        self._clock = None
        self._trial: str | None = None
        self._mark = 0  # connections counted before the current trial (its page's, if one was connected)
        self.presented: dict | None = None

    def present(self, task: dict, clock: Any) -> None:
        self._clock = clock
        self.presented = {k: v for k, v in task.items() if k != "participant"}
        # a trial shown while no page is there waits for one (within the method's timeout); only a page lost
        # during the trial is a fault
        self._mark = self.server.pages_before()
        self._trial = self.server.show(task_view(task, self.options.width_px, self.options.height_px))

    def poll(self) -> list[dict]:
        if self._trial is None or self._clock is None:
            return []
        lost = self.server.lost_for()
        # a page was there during the trial: connected when it was shown, or since (however briefly)
        if self.server.connections > self._mark and lost > self.options.reconnect_s:
            raise DeviceFault(f"the participant's page has been disconnected for {lost:.1f} s during the trial "
                              f"(more than reconnect_s = {self.options.reconnect_s:g} s)", self.role, "disconnected")
        rows = self.server.take()
        if not rows:
            return []
        mono_to_run = self._clock.now() - time.monotonic()  # the run's clock is monotonic time from its start
        return [{"t": r["t_mono"] + mono_to_run, "x": r["x"], "y": r["y"], "stroke": r["stroke"],
                 "pointer": r["pointer"], "pressure": r["pressure"], "width": r["width"], "height": r["height"]}
                for r in rows]

    @property
    def shown(self) -> str | None:
        """The opaque id of the trial the page shows (the page's ``data-trial``), None between trials."""
        return self._trial

    def done(self) -> bool:
        return self._trial is not None and self.server.finished

    def events(self) -> list[tuple[str, str]]:
        """Connection events since the last call: (kind, message)."""
        return self.server.take_events()

    @property
    def screen(self) -> dict:
        """The screen as recorded with a trial: the options' nominal values, then what the page measured.

        ``mm_per_px`` (with the option ``screen_width_mm``, the physical width of the screen, its short side):
        mm per figure px, the unit of the samples, so that metrics convert to mm.
        """
        out = dict(self._nominal)
        scr = self.server.screen
        if scr:
            out.update({"width_px": scr["inner_w"], "height_px": scr["inner_h"], "device_pixel_ratio": scr["dpr"],
                        "screen_w_px": scr["screen_w"], "screen_h_px": scr["screen_h"],
                        "canvas_left_px": scr["canvas_left"], "canvas_top_px": scr["canvas_top"],
                        "canvas_w_px": scr["canvas_w"], "canvas_h_px": scr["canvas_h"],
                        "canvas_scale": scr["scale"]})
            if self.options.screen_width_mm:
                # a maker's "width" is the short side; screen.width is the long one on a turned Android device
                short = min(scr["screen_w"], scr["screen_h"])
                out["mm_per_px"] = self.options.screen_width_mm / short * scr["scale"]
        out["refused_messages"] = self.server.refused
        return out

    def safe_state(self) -> None:
        # nothing moves; the participant sees the waiting screen and no more samples are taken
        self._trial = None
        self.server.show(None)

    def close(self) -> None:
        self.server.close()

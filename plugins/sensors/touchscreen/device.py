"""The touchscreen device: presents a stimulus, then yields touch samples until the participant is done.

Interface (shared by every backend, so a protocol runs unchanged on the
virtual writer and on the capture page in a participant's browser,
``real.py``):

- ``screen``: what converts the samples: ``width_px``/``height_px`` (CSS px),
  ``device_pixel_ratio`` (device px per CSS px) and the pointer type.
- ``present(task, clock)``: show a stimulus; ``task`` is a dict with
  ``figure``, ``kind`` ("trace" or "word"), ``offset`` (the displaced copy's
  start circle relative to the figure, CSS px), ``posture``, ``participant``
  (the engine's ParticipantState) and ``seed``.
- ``poll()``: touch samples since the last poll, each a dict
  ``{t, x, y, stroke, pointer}``: t in s on the run clock, x/y in CSS px
  (origin top-left, y down, the Pointer Events convention), stroke the
  0-based index of the touch-down, pointer the Pointer Events pointerId.
- ``done()``: the participant has finished (the virtual writer: after its
  last lift; the real page: the participant pressed "done").

The sim backend's assumptions are the virtual writer's
(``softlab_plugins.methods.fingerpen.writer``): it writes the whole trace
when the stimulus is presented, then releases each sample once the run
clock has reached its time, so on the virtual clock the method sees the
samples arrive at ~50 Hz exactly as from a page.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class SimTouchscreen:
    """A virtual participant's touches on a virtual phone screen."""

    # beyond the PointSource interface: present() shows a stimulus (a command, refused after an
    # emergency stop); done() only reads
    COMMANDS = {"present": None}
    QUERIES = ("done",)

    def __init__(self, options: Any, role: str = "screen"):
        self.options = options
        self.role = role
        self.screen = {
            "width_px": float(options.width_px),
            "height_px": float(options.height_px),
            "device_pixel_ratio": float(options.device_pixel_ratio),
            "pointer_type": "touch",
            "backend": "sim",
        }
        if options.screen_width_mm:
            # the virtual writer draws in figure px = the canvas's CSS px: its short side spans the width in mm
            self.screen["mm_per_px"] = options.screen_width_mm / min(options.width_px, options.height_px)
        self._clock = None
        self._cols: dict[str, np.ndarray] | None = None
        self._next = 0
        self.presented: dict | None = None

    # -- the interface ------------------------------------------------------------------
    def present(self, task: dict, clock: Any) -> None:
        from softlab_plugins.methods.fingerpen.figures import figure
        from softlab_plugins.methods.fingerpen.writer import model_of, write_strokes, writer_params

        self._clock = clock
        self.presented = dict(task)
        state = task.get("participant")
        model = model_of(state)
        posture = str(task.get("posture", ""))
        practice = state.practice(**{model.posture_variable: posture}) if state is not None else 0
        seed = int(getattr(state, "seed", 0) or 0)
        params = writer_params(model, seed, posture, practice)
        rng = np.random.default_rng([int(task.get("seed", 0)), 0x70C4])
        fig = figure(task["figure"])
        if fig.kind == "word":
            bx, by, bw, bh = fig.box
            cols = write_strokes(fig.strokes, params, model, rng, scale_about=(bx + bw / 2, by + bh / 2))
        else:
            cols = write_strokes(fig.strokes, params, model, rng, offset=tuple(task.get("offset", (0.0, 0.0))))
        # the participant reacts before the first touch: 0.3–0.7 s after the stimulus appears
        t0 = clock.now() + float(self.options.reaction_s) * (0.75 + 0.5 * rng.random())
        cols["t"] = cols["t"] + t0
        cols["pointer"] = np.full(len(cols["t"]), 1.0 if params.pointer == "touch" else 2.0)
        self.screen["pointer_type"] = params.pointer
        self._cols = cols
        self._next = 0

    def poll(self) -> list[dict]:
        if self._cols is None or self._clock is None:
            return []
        now = self._clock.now()
        t = self._cols["t"]
        end = int(np.searchsorted(t, now + 1e-12, side="right"))
        out = [
            {"t": float(t[i]), "x": float(self._cols["x"][i]), "y": float(self._cols["y"][i]),
             "stroke": int(self._cols["stroke"][i]), "pointer": int(self._cols["pointer"][i])}
            for i in range(self._next, end)
        ]
        self._next = max(self._next, end)
        return out

    def done(self) -> bool:
        return self._cols is not None and self._next >= len(self._cols["t"])

    def safe_state(self) -> None:
        # a screen has nothing to make safe; stop releasing samples
        self._cols = None

    def close(self) -> None:
        self._cols = None

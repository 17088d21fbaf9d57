"""The monitor app: one RunScreen fed by a source (live bus or store), operator keys, modal prompts.

Threading: the engine runs in its own thread; its documents reach this app
only through the feed, a queue the engine appends to and this app polls
(the source's ``poll_s``: 0.1 s live, 0.5 s from the store) — nothing runs
on the engine's thread for the monitor but one C-level append per document
(softlab.tui.feed says why). Redraws are coalesced to at most
``MAX_REDRAW_HZ`` and paced to keep the UI thread's CPU share under
``UI_CPU_BUDGET`` (see ``_redraw_due_in``), which counts the feed's
decimation too.

Keys: ``!``/F12 emergency stop (F12 is a priority binding, so it works even
while typing in a text field, where ``!`` is just a character), p pause,
r resume, a abort trial, s stop run (the app leaves once the run has
stopped), n note, v verdict, g ready, t which plots, b operator/participant
view, q quit (asks to stop a run that is still going). Textual's ``Footer``
shows the keys of the screen in front (each modal screen has its own), and
``check_action`` hides the keys that would do nothing: every control key in
``softlab monitor`` (no engine connection), the run's controls once it is
over, p while paused and r while not, g unless a phase waits for it, v unless
a request was put off, t in the participant's view or with no stream. The
bindings are refreshed only when one of those changes (``_bindings_key``), so
the footer is rebuilt a few times a run, never per redraw. Every operator
call goes through ``_send`` to ``self.control`` (the source's controller).
"""

from __future__ import annotations

import gc
import time
from typing import Any

from textual.app import App
from textual.binding import Binding

from softlab.tui.model import RunModel
from softlab.tui.screens import (NoteScreen, PromptScreen, QuestionnaireScreen, QuitScreen, RunScreen, StreamsScreen,
                                 VerdictScreen)

MAX_REDRAW_HZ = 4.0
UI_CPU_BUDGET = 0.02  # share of wall time the UI thread may spend between redraws
MAX_WAIT_S = 1.0  # the slowest redraw pace, whatever a redraw costs
POLL_S = 0.5
FREEZE_AFTER_REDRAWS = 2  # the live app freezes its heap out of the collector then (see _freeze_heap)
CONTROL_ACTIONS = {"pause", "resume", "abort_trial", "stop_run", "emergency_stop", "note", "verdict", "ready"}


class SoftlabApp(App):
    """Watches one run; controls it when the source is live."""

    CSS_PATH = "softlab.tcss"
    TITLE = "softlab"
    ENABLE_COMMAND_PALETTE = False
    BINDINGS = [
        Binding("f12", "emergency_stop", "E-STOP", priority=True, show=False),
        Binding("exclamation_mark", "emergency_stop", "E-STOP", key_display="!"),
        Binding("p", "pause", "pause"),
        Binding("r", "resume", "resume"),
        Binding("a", "abort_trial", "abort"),
        Binding("s", "stop_run", "stop"),
        Binding("n", "note", "note"),
        Binding("v", "verdict", "verdict"),
        Binding("g", "ready", "ready"),
        Binding("t", "pick_streams", "plots"),
        Binding("b", "toggle_view", "view"),
        Binding("q", "quit_app", "quit"),
        Binding("ctrl+q", "quit_app", "Quit", priority=True, show=False),  # Textual's own quit would not ask
    ]

    def __init__(self, source: Any, participant_view: bool | None = None, poll_s: float | None = None,
                 exit_on_finish: bool = False):
        super().__init__()
        self.exit_on_finish = exit_on_finish  # leave as soon as the run is over (benchmarks, scripts)
        self.source = source
        self.control = source.control
        self.model = RunModel()
        # the live feed is polled often (nothing wakes the UI from the engine's thread); the store, slowly
        self.poll_s = poll_s if poll_s is not None else float(getattr(source, "poll_s", POLL_S))
        source.prime(self.model)
        if participant_view is None:
            # a blinded protocol starts in the participant's view: the screen may face them
            participant_view = bool(self.model.blinded)
        self.run_screen = RunScreen(participant_view=participant_view, read_only=self.control is None)
        self._last_redraw = 0.0
        self._cpu_at_redraw = 0.0
        self.redraws = 0  # model refreshes done (the benchmark reports the rate)
        self._heap_frozen = False
        self._timer = None
        self._modal_request: str | None = None
        self._stop_requested = False
        self._deferred: set[str] = set()  # requests put off with esc, until `v` brings them back
        self.sent: list[tuple] = []  # control calls made, for the record (and tests)
        self._pause_sent: bool | None = None  # p/r pressed, until the run's status says so itself
        self._status_seen = self.model.status
        self._bindings_shown: tuple | None = None

    # -- life cycle -----------------------------------------------------------------
    def on_mount(self) -> None:
        self.push_screen(self.run_screen)
        self.set_interval(self.poll_s, self._poll)
        self.call_after_refresh(self.refresh_model)

    def on_unmount(self) -> None:
        self.source.close()
        if self._heap_frozen:
            gc.unfreeze()
            self._heap_frozen = False

    def _freeze_heap(self) -> None:
        """Take the UI's start-up heap out of the cyclic collector's sight (``gc.freeze``).

        The engine's thread allocates a few objects per document, so it runs
        most of the process's garbage collections, and each one traverses every
        tracked object, the UI's too: a mounted Textual app holds tens of
        thousands (widgets, styles, caches). With the monitor attached the
        engine's own CPU per document rose (bench_monitor.py prints it by
        thread), and with the collector off it did not. Frozen objects are
        still freed by reference counting; only cycles among them wait for
        ``gc.unfreeze`` when the app leaves. Done once, after the first full
        draws (most of what the app will ever hold exists by then).
        """
        gc.collect()
        gc.freeze()
        self._heap_frozen = True

    def _poll(self) -> None:
        """A poll tick: redraw (paced) when documents wait, and at least every POLL_S for the clocks."""
        pending = getattr(self.source, "pending", None)
        if pending is None or pending() or time.monotonic() - self._last_redraw >= POLL_S:
            self._paced_refresh()

    def _paced_refresh(self, rearm: bool = True) -> None:
        """Redraw now, or set one timer for when the pacing allows it (never more than one pending)."""
        wait = self._redraw_due_in()
        if wait <= 0:
            self.refresh_model()
        elif self._timer is None:
            self._timer = self.set_timer(wait, self._timed_refresh if rearm else self._final_refresh)

    def _redraw_due_in(self) -> float:
        """Seconds until the next redraw may start.

        At most MAX_REDRAW_HZ, and no sooner than keeps this thread's CPU time
        (everything the UI did since the last redraw: documents, widgets,
        Textual's compositor) under UI_CPU_BUDGET of the wall time: the engine
        shares the interpreter with the UI, so a slow terminal or a busy
        machine lowers the frame rate, not the engine's rate. Wall and CPU
        time only pace drawing here; nothing shown depends on them.
        """
        elapsed = time.monotonic() - self._last_redraw
        used = time.thread_time() - self._cpu_at_redraw
        # one-off work (start-up, a modal screen) must not freeze the screen: redraw at least every MAX_WAIT_S
        return min(MAX_WAIT_S, max(1.0 / MAX_REDRAW_HZ, used / UI_CPU_BUDGET)) - elapsed

    def _timed_refresh(self) -> None:
        self._timer = None
        # the estimate made when the timer was set did not see the drawing that followed it: check once
        # more (once only: each check costs CPU that would push the next one later again)
        self._paced_refresh(rearm=False)

    def _final_refresh(self) -> None:
        self._timer = None
        self.refresh_model()

    def refresh_model(self) -> None:
        """Apply new documents, redraw, and open the next modal request if any."""
        if not self.run_screen.is_mounted:
            return  # documents wait in the source until the screen can show them
        self._last_redraw = time.monotonic()
        self._cpu_at_redraw = time.thread_time()
        self.redraws += 1
        if self.redraws == FREEZE_AFTER_REDRAWS and self.source.live and not self._heap_frozen:
            self._freeze_heap()
        docs = self.source.drain()
        before = self.model.version
        self.model.apply_all(docs)
        windows = self.source.windows() if self.source.streams_changed else None
        if self.model.version != before or windows is not None:
            self.run_screen.show(self.model, windows)
        kinds = {d.get("kind") for d in docs if d.get("type") == "event"}
        if self.model.status != self._status_seen or kinds & {"pause", "resume"}:
            self._status_seen = self.model.status
            self._pause_sent = None  # the documents have caught up with the key pressed
        self._refresh_bindings_if_changed()
        if "estop" in kinds:
            self._estop_shown()
        self._open_next_request()
        if (self._stop_requested or self.exit_on_finish) and (self.model.run_over or self.source.run_over()):
            self.exit()

    # -- requests (prompts, questionnaires, verdicts) -----------------------------------
    def _scrub(self):
        return self.model.scrub if self.run_screen.participant_view else (lambda s: s)

    def _open_next_request(self) -> None:
        if self.control is None or self._modal_request is not None:
            return
        req = next((r for r in self.model.requests if r.id not in self._deferred), None)
        if req is None:
            return
        self._modal_request = req.id
        scrub = self._scrub()
        if req.kind == "verdict-needed":
            idx = int(req.data.get("index", -1))
            rec = self.model.trials.get(idx)
            what = ""
            if rec is not None and not self.run_screen.participant_view:
                what = ", ".join(f"{k}={v}" for k, v in rec.cell) + (f" — {rec.outcome}" if rec.outcome else "")
            self.push_screen(VerdictScreen(idx, what, scrub), lambda v, r=req: self._answered(r, v))
        elif req.kind == "prompt":
            d = req.data
            self.push_screen(PromptScreen(str(d.get("prompt", "")), d.get("choices"), d.get("default"), scrub),
                             lambda v, r=req: self._answered(r, v))
        elif req.kind == "questionnaire":
            d = req.data
            self.push_screen(
                QuestionnaireScreen(str(d.get("questionnaire", "questionnaire")), list(d.get("items") or []),
                                    str(d.get("participant", "")), scrub),
                lambda v, r=req: self._answered(r, v),
            )

    def _answered(self, req, value) -> None:
        self._modal_request = None
        if value is None:  # put off: it stays pending; `v` (or the next redraw) brings it back
            self._deferred.add(req.id)
            self._refresh_bindings_if_changed()
            return
        if req.kind == "verdict-needed":
            self._send("verdict", int(req.data.get("index", -1)), bool(value))
        else:
            self._send("answer", req.id, value)
        self.model.mark_answered(req.id)
        self.refresh_model()

    # -- control --------------------------------------------------------------------------
    def _send(self, name: str, *args) -> bool:
        """Call the engine; a refusal (e.g. a prompt answered meanwhile) is logged, never a crash."""
        self.sent.append((name, *args))
        if self.control is None:
            return False
        try:
            getattr(self.control, name)(*args)
            return True
        except Exception as exc:  # the engine refuses with a SoftlabError; the operator sees why
            from softlab.tui.model import EventLine

            self.model._log(EventLine(self.model.t_now, None, "refused", f"{name}: {exc}"))
            self.model.version += 1
            self.notify(f"{name} refused: {exc}", severity="warning")
            return False

    def _over(self) -> bool:
        return self.model.run_over or self.source.run_over()

    def _paused(self) -> bool:
        return self._pause_sent if self._pause_sent is not None else self.model.status == "paused"

    def _has_deferred(self) -> bool:
        return any(r.id in self._deferred for r in self.model.requests)

    def _bindings_key(self) -> tuple:
        """Everything ``check_action`` depends on: the footer is rebuilt when (and only when) it changes."""
        return (self.control is None, self._over(), self._paused(), self.model.gate_waiting, self._has_deferred(),
                self.run_screen.participant_view, bool(self.run_screen.stream_names()))

    def _refresh_bindings_if_changed(self) -> None:
        key = self._bindings_key()
        if key != self._bindings_shown:
            self._bindings_shown = key
            self.refresh_bindings()

    def check_action(self, action: str, parameters) -> bool | None:
        """False hides a key (the footer leaves it out and pressing it does nothing): see the module's docstring."""
        if action in CONTROL_ACTIONS and self.control is None:
            return False  # read-only monitor: hide the keys
        if action == "emergency_stop" or action not in CONTROL_ACTIONS | {"pick_streams"}:
            return True  # the E-STOP is never hidden; view and quit always work
        if action == "pick_streams":
            return not self.run_screen.participant_view and bool(self.run_screen.stream_names())
        if self._over():
            return False
        if action == "pause":
            return not self._paused()
        if action == "resume":
            return self._paused()
        if action == "ready":
            return self.model.gate_waiting
        if action == "verdict":
            return self._has_deferred()
        return True

    def action_emergency_stop(self) -> None:
        if self.control is None:
            return
        self._send("emergency_stop")
        self._estop_shown()

    def _estop_shown(self) -> None:
        try:
            self.run_screen.query_one("#estop").fired()
        except Exception:
            pass

    def action_pause(self) -> None:
        if self._send("pause"):
            self._pause_sent = True
        self._refresh_bindings_if_changed()

    def action_resume(self) -> None:
        if self._send("resume"):
            self._pause_sent = False
        self._refresh_bindings_if_changed()

    def action_abort_trial(self) -> None:
        self._send("abort_trial")

    def action_stop_run(self) -> None:
        self._stop_requested = True
        self._send("stop")
        self.refresh_model()

    def action_ready(self) -> None:
        if self._send("ready"):
            self.model.mark_ready()
        self.refresh_model()

    def action_note(self) -> None:
        def done(text):
            if text:
                self._send("note", text)

        self.push_screen(NoteScreen(), done)

    def action_verdict(self) -> None:
        self._deferred.clear()
        self._open_next_request()
        self._refresh_bindings_if_changed()

    def action_toggle_view(self) -> None:
        self.run_screen.set_view(not self.run_screen.participant_view)
        self.run_screen.show(self.model, self.source.windows())
        self._refresh_bindings_if_changed()

    def action_pick_streams(self) -> None:
        """A modal listing every stream, ticked when shown: space ticks, Enter applies, Esc leaves as it was."""
        names = self.run_screen.stream_names()

        def done(shown):
            if shown is not None:
                self.run_screen.show_streams(set(shown))

        self.push_screen(StreamsScreen(names, self.run_screen.shown_streams()), done)

    def action_quit_app(self) -> None:
        # a second terminal's monitor (a remote control, softlab.engine.control) leaves the run to its own process
        if self.control is None or getattr(self.control, "remote", False) or self.model.run_over \
                or self.source.run_over():
            self.exit()
            return

        def done(choice):
            if choice == "stop":
                self.action_stop_run()

        self.push_screen(QuitScreen(), done)

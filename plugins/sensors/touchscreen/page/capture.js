// The FingerPen capture page (softlab touchscreen sensor, backend "real").
// Shows the current trial's canvas, captures Pointer Events with their coalesced samples and streams
// them to softlab in numbered batches over one WebSocket; resends what was not acknowledged after a
// lost connection. Shows the participant only the task: no names, no numbers. Message format:
// softlab_plugins/sensors/touchscreen/messages.py.
"use strict";
(function () {
  var FIG_W = 390, FIG_H = 844;          // the figures' canvas, figure px
  var FLUSH_MS = 50, MAX_BATCH = 256;    // a batch every 50 ms, or sooner when this many samples wait
  var canvas = document.getElementById("task");
  var g = canvas.getContext("2d");
  var msgEl = document.getElementById("message");
  var doneBtn = document.getElementById("done");
  var token = new URLSearchParams(location.search).get("token");
  var ws = null, retryMs = 250, resumed = false;  // resumed: softlab said where this connection starts
  var task = null;                        // {trial, kind, strokes, box, offset}
  var seq = 0, unacked = [], pending = [], trace = [], strokes = 0, wantDone = false;
  var active = {};                        // pointerId -> its stroke's number, while touching
  var geom = {scale: 1, left: 0, top: 0};

  function clock(ts) { return performance.timeOrigin + ts; }  // ms since 1970, the same after a reload

  function layout() {
    var w = window.innerWidth, h = window.innerHeight;
    var s = Math.min(1, w / FIG_W, h / FIG_H);  // never larger than the figures' CSS size; smaller screens shrink
    var dpr = window.devicePixelRatio || 1;
    canvas.style.width = (FIG_W * s) + "px";
    canvas.style.height = (FIG_H * s) + "px";
    canvas.width = Math.round(FIG_W * s * dpr);
    canvas.height = Math.round(FIG_H * s * dpr);
    g.setTransform(s * dpr, 0, 0, s * dpr, 0, 0);
    var r = canvas.getBoundingClientRect();
    geom = {scale: s, left: r.left, top: r.top, width: r.width, height: r.height, dpr: dpr};
    draw();
  }

  function hello() {
    send({type: "hello", screen: {
      screen_w: screen.width, screen_h: screen.height, inner_w: window.innerWidth, inner_h: window.innerHeight,
      dpr: geom.dpr, canvas_left: geom.left, canvas_top: geom.top, canvas_w: geom.width, canvas_h: geom.height,
      scale: geom.scale}});
  }

  function send(obj) {
    if (ws && ws.readyState === 1) { ws.send(JSON.stringify(obj)); return true; }
    return false;
  }

  function say(text) { msgEl.textContent = text; }

  // -- drawing ------------------------------------------------------------------------------
  function path(points, dx, dy) {
    g.beginPath();
    for (var i = 0; i < points.length; i++) {
      var p = points[i];
      if (i === 0) g.moveTo(p[0] + dx, p[1] + dy); else g.lineTo(p[0] + dx, p[1] + dy);
    }
  }

  function draw() {
    g.clearRect(0, 0, FIG_W, FIG_H);
    if (!task) return;
    var dx = 0, dy = 0;
    g.lineJoin = "round"; g.lineCap = "round";
    if (task.kind === "word") {
      var b = task.box;
      g.strokeStyle = "#f0f0f0"; g.lineWidth = 2;
      g.strokeRect(b[0], b[1], b[2], b[3]);
    } else {
      dx = task.offset[0]; dy = task.offset[1];
      var start = task.strokes[0][0];
      // the lower area, where the finger moves: faintly lit
      var lo = task.area;
      g.fillStyle = "#333"; g.fillRect(lo[0], lo[1], lo[2], lo[3]);
      g.strokeStyle = "#9a9a9a"; g.lineWidth = 2;
      for (var k = 0; k < task.strokes.length; k++) { path(task.strokes[k], 0, 0); g.stroke(); }
      g.fillStyle = "#2f6fff";             // the figure's start: blue dot
      g.beginPath(); g.arc(start[0], start[1], 7, 0, 2 * Math.PI); g.fill();
      g.strokeStyle = "#ffffff"; g.lineWidth = 2.5;   // where the finger starts: white circle
      g.beginPath(); g.arc(start[0] + dx, start[1] + dy, 14, 0, 2 * Math.PI); g.stroke();
    }
    // the trace, on the figure (the touches moved back by the offset)
    g.strokeStyle = "#ffb000"; g.lineWidth = 2.5;
    var byStroke = {};                     // two fingers' samples interleave: each stroke is its own line
    for (var i = 0; i < trace.length; i++) (byStroke[trace[i][2]] = byStroke[trace[i][2]] || []).push(trace[i]);
    for (var k2 in byStroke) { path(byStroke[k2], -dx, -dy); g.stroke(); }
  }

  // -- capture ------------------------------------------------------------------------------
  function sample(e, phase) {
    var s = geom.scale;
    var x = (e.clientX - geom.left) / s, y = (e.clientY - geom.top) / s;
    var p = typeof e.pressure === "number" && isFinite(e.pressure) ? Math.min(1, Math.max(0, e.pressure)) : 0;
    var w = isFinite(e.width) ? Math.max(0, e.width / s) : 0, h = isFinite(e.height) ? Math.max(0, e.height / s) : 0;
    pending.push([clock(e.timeStamp), x, y, p, w, h, e.pointerId, phase]);
    if (phase === 0) active[e.pointerId] = strokes++;   // each finger draws its own stroke
    trace.push([x, y, active[e.pointerId]]);
    if (pending.length >= MAX_BATCH) flush();
  }

  function onDown(e) {
    if (!task || wantDone) return;
    e.preventDefault();
    try { canvas.setPointerCapture(e.pointerId); } catch (err) { /* the pointer is already gone */ }
    sample(e, 0);
  }

  function onMove(e) {
    if (!task || !(e.pointerId in active)) return;
    e.preventDefault();
    var list = typeof e.getCoalescedEvents === "function" ? e.getCoalescedEvents() : [];
    if (!list || !list.length) list = [e];
    for (var i = 0; i < list.length; i++) sample(list[i], 1);
    draw();
  }

  function onUp(e) {
    if (!task || !(e.pointerId in active)) return;
    sample(e, 2);
    delete active[e.pointerId];
    flush();
    doneBtn.disabled = false;
    draw();
  }

  function flush() {
    if (!task || !pending.length) return;
    // two fingers' pointermoves each bring their own coalesced samples: A's then B's, their times
    // interleaved; softlab takes a batch only in time order (a stable sort keeps each pointer's own order)
    pending.sort(function (a, b) { return a[0] - b[0]; });
    var b = {type: "batch", trial: task.trial, seq: ++seq, samples: pending};
    pending = [];
    unacked.push(b);
    if (resumed) send(b);  // after a reconnection, only once softlab said which batches it has
  }

  function maybeDone() {
    if (wantDone && resumed && task && !pending.length && !unacked.length) send({type: "done", trial: task.trial, seq: seq});
  }

  // -- messages from softlab ---------------------------------------------------------------
  function onMessage(ev) {
    var m;
    try { m = JSON.parse(ev.data); } catch (err) { return; }
    if (m.type === "sync") {
      send({type: "sync", n: m.n, page_ms: clock(performance.now())});
    } else if (m.type === "task") {
      resumed = true;
      if (!task || task.trial !== m.trial) {       // a new trial
        pending = []; unacked = []; trace = (m.trace || []).slice(); strokes = 0;
        for (var j = 0; j < trace.length; j++) strokes = Math.max(strokes, trace[j][2] + 1);
        seq = m.seq || 0; wantDone = false; active = {};
      } else {                                     // the same trial after a reconnection: resend the rest
        unacked = unacked.filter(function (b) { return b.seq > m.seq; });
        if (!unacked.length && seq > m.seq) seq = m.seq;   // this page was reloaded meanwhile
        for (var i = 0; i < unacked.length; i++) send(unacked[i]);
      }
      task = m;
      document.body.setAttribute("data-trial", m.trial);  // an opaque id: lets a script see a new trial
      say("");
      doneBtn.hidden = false;
      doneBtn.disabled = strokes === 0;
      draw();
      maybeDone();
    } else if (m.type === "ack") {
      if (task && m.trial === task.trial) unacked = unacked.filter(function (b) { return b.seq > m.seq; });
      maybeDone();
    } else if (m.type === "wait") {
      resumed = true;
      task = null; trace = []; pending = []; unacked = []; wantDone = false; active = {};
      document.body.setAttribute("data-trial", "");
      doneBtn.hidden = true;
      say("Please wait…");
      draw();
    } else if (m.type === "refused") {
      if (window.console) console.warn("softlab refused a message: " + m.why);
    }
  }

  function connect() {
    var proto = location.protocol === "https:" ? "wss:" : "ws:";
    ws = new WebSocket(proto + "//" + location.host + "/ws" + (token ? "?token=" + encodeURIComponent(token) : ""));
    resumed = false;
    ws.onopen = function () { retryMs = 250; hello(); };
    ws.onmessage = onMessage;
    ws.onclose = function (ev) {
      ws = null;
      if (ev.code === 1001) { task = null; draw(); doneBtn.hidden = true; say("Thank you."); return; }
      if (ev.code === 4001) {  // a newer page took over (another tab or device): stay away, or the two fight
        task = null; draw(); doneBtn.hidden = true; say("The task is open on another screen. Reload to use this one.");
        return;
      }
      say(task ? "" : "Connecting…");
      setTimeout(connect, retryMs);
      retryMs = Math.min(2000, retryMs * 2);
    };
  }

  canvas.addEventListener("pointerdown", onDown);
  canvas.addEventListener("pointermove", onMove);
  canvas.addEventListener("pointerup", onUp);
  canvas.addEventListener("pointercancel", onUp);
  doneBtn.addEventListener("click", function () { wantDone = true; flush(); doneBtn.disabled = true; maybeDone(); });
  window.addEventListener("resize", function () { layout(); hello(); });
  setInterval(flush, FLUSH_MS);
  doneBtn.hidden = true;
  layout();
  connect();
})();

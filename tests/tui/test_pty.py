"""`softlab run` in a real pseudo-terminal: the monitor opens, shows the protocol and trial progress, and the
stop key ends the run cleanly and the process exits (code 1: stopped, resumable)."""

import os
import re
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
pty = pytest.importorskip("pty")
pytest.importorskip("softlab.engine.runner", reason="the engine (softlab.engine.runner) is not there yet")

# CSI / OSC / other escape sequences: what remains is the text the terminal would draw
ANSI = re.compile(r"\x1b\[[0-?]*[ -/]*[@-~]|\x1b\][^\x07\x1b]*(?:\x07|\x1b\\)|\x1b[PX^_][^\x1b]*\x1b\\|\x1b[@-Z\\-_]")


def _set_size(fd, rows=24, cols=80):
    import fcntl
    import struct
    import termios

    fcntl.ioctl(fd, termios.TIOCSWINSZ, struct.pack("HHHH", rows, cols, 0, 0))


class Terminal:
    """A child process on a pseudo-terminal; ``text`` is everything it drew, escape sequences removed."""

    def __init__(self, argv, env):
        master, slave = pty.openpty()
        _set_size(slave)
        self.proc = subprocess.Popen(argv, stdin=slave, stdout=slave, stderr=slave, env=env, cwd=str(REPO),
                                     close_fds=True, start_new_session=True)
        os.close(slave)
        self.fd = master
        self.raw = b""

    @property
    def text(self) -> str:
        return ANSI.sub("", self.raw.decode("utf-8", "replace"))

    def read_until(self, pattern: str, deadline_s: float) -> bool:
        """Read output until ``pattern`` (a regex) shows up, the child exits, or the deadline passes."""
        end = time.monotonic() + deadline_s
        rx = re.compile(pattern)
        while time.monotonic() < end:
            if rx.search(self.text):
                return True
            r, _, _ = select.select([self.fd], [], [], 0.2)
            if r:
                try:
                    chunk = os.read(self.fd, 65536)
                except OSError:  # the child closed the terminal
                    return bool(rx.search(self.text))
                if not chunk:
                    break
                self.raw += chunk
            elif self.proc.poll() is not None:
                break
        return bool(rx.search(self.text))

    def send(self, keys: str) -> None:
        os.write(self.fd, keys.encode())

    def hang_up(self) -> None:
        """The terminal goes away (an ssh link dropped, a tmux server killed): the master side closes."""
        os.close(self.fd)
        self.fd = None

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        if self.fd is not None:
            os.close(self.fd)


def _start(tmp_path):
    sys.path.insert(0, str(HERE))
    import tuifake

    protocol = tmp_path / "tui-demo.yaml"
    # wall_s: real time per state, so the run is still going when the test presses the stop key
    protocol.write_text(tuifake.protocol_text(ticks=100, wall_s=0.3, reps=10))
    store = tmp_path / "store.sqlite"
    env = dict(os.environ)
    env.update(
        PYTHONPATH=os.pathsep.join([str(HERE), str(REPO)]),
        SOFTLAB_EXTRA_PLUGINS="tuifake",
        SOFTLAB_PLUGINS="criteria",  # the built-in criteria only: no heavy plugin imports in the child
        TERM="xterm-256color",
        COLUMNS="80",
        LINES="24",
    )
    env.pop("TEXTUAL", None)
    return Terminal([sys.executable, "-m", "softlab", "run", str(protocol), "--store", str(store)], env), store


def test_softlab_run_shows_the_monitor_and_the_stop_key_ends_it(tmp_path):
    term, store = _start(tmp_path)
    try:
        assert term.read_until(r"tui-demo", 90), term.text[-2000:]
        assert term.read_until(r"trial\s+\d+\s+of\s+40", 60), term.text[-2000:]
        assert term.read_until(r"state\s+(approach|contact|close|lift)", 60), term.text[-2000:]
        # the progress moves on: a later trial number appears (the first one has finished)
        assert term.read_until(r"trial\s+([2-9]|[1-3]\d)\s+of\s+40", 90), term.text[-2000:]
        term.send("s")
        term.read_until(r"(?!x)x", 60)  # drain until the child exits (pattern never matches)
        code = term.proc.wait(timeout=60)
    finally:
        term.close()
    assert code == 1, term.text[-2000:]  # stopped (resumable), not done and not crashed
    assert "Traceback" not in term.text

    from softlab.store.read import read_store

    with read_store(store) as reader:
        (run,) = reader.runs()
        assert run["status"] == "stopped"
        assert 0 < run["n_finished"] < 40


def test_a_hang_up_stops_the_run_and_the_monitor_leaves(tmp_path):
    """The terminal dies under a live monitor and the process gets SIGHUP: the run stops cleanly (resumable,
    the signal recorded as the reason) and the process exits, instead of drawing into a dead terminal."""
    import signal

    term, store = _start(tmp_path)
    try:
        assert term.read_until(r"trial\s+([2-9]|[1-3]\d)\s+of\s+40", 120), term.text[-2000:]
        term.hang_up()
        term.proc.send_signal(signal.SIGHUP)
        code = term.proc.wait(timeout=60)
    finally:
        term.close()
    assert code == 1  # stopped (resumable)

    from softlab.store.read import read_store

    with read_store(store) as reader:
        (run,) = reader.runs()
        assert run["status"] == "stopped"
        assert 0 < run["n_finished"] < 40
        assert "SIGHUP" in (run["reason"] or "")

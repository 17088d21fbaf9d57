"""The Mag-Gripper driver's command round trip against the emulated firmware, beside a pty echo.

Three round trips, measured in interleaved rounds (so that a busy machine
slows all three alike):

- driver: ``SerialMagGripper`` sends ``PING`` and waits for its ACK, through
  its reader thread, to the real firmware running in simavr behind the
  harness's pty (heartbeats and 20 Hz telemetry running, as in a trial);
- raw: the same frame written and its ACK read with bare pyserial (no driver
  threads): what the firmware, the simulated UART at 115200 baud and the
  harness cost;
- echo: a thread echoing each line back on a plain pty pair: what the pty
  and pyserial cost alone.

Prints the median and range of each (ms) and the ratios driver/raw and
driver/echo. Needs the firmware toolchain (``scripts/setup.sh``).

    python benchmarks/bench_mag_gripper_link.py --n 200
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import threading
import time
import tty
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def echo_pair():
    """A pty whose far end echoes every line: (slave path, stop)."""
    master, slave = os.openpty()
    tty.setraw(slave)
    stop = threading.Event()

    def run():
        buf = b""
        while not stop.is_set():
            try:
                buf += os.read(master, 256)
            except OSError:
                return
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                os.write(master, line + b"\n")

    threading.Thread(target=run, daemon=True).start()

    def close():
        stop.set()
        os.close(master)
        os.close(slave)

    return os.ttyname(slave), close


def read_reply(port, want: bytes) -> None:
    while True:
        line = port.readline()
        if not line:
            raise RuntimeError("no reply")
        if line.startswith(want):
            return


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=200, help="round trips of each kind")
    args = ap.parse_args(argv)
    if not 1 <= args.n <= 100_000:
        print("error: --n must be in 1..100000", file=sys.stderr)
        return 2

    import serial

    from softlab_plugins.grippers.mag_gripper import emulator, protocol as pr
    from softlab_plugins.grippers.mag_gripper.real import SerialMagGripper

    missing = emulator.missing_tools()
    if missing:
        print(f"error: the emulated firmware needs {', '.join(missing)} (scripts/setup.sh installs them)",
              file=sys.stderr)
        return 2
    elf, harness = emulator.build(ROOT / "build" / "mag_gripper")
    frame = pr.encode(1, "PING")
    times: dict[str, list[float]] = {"driver": [], "raw": [], "echo": []}
    echo_path, echo_close = echo_pair()
    with emulator.Emulator(elf, harness) as emu_driver, emulator.Emulator(elf, harness) as emu_raw:
        g = SerialMagGripper(emu_driver.port, timeout=1.0)
        raw = serial.Serial(emu_raw.port, 115200, timeout=1.0)
        echo = serial.Serial(echo_path, 115200, timeout=1.0)
        try:
            seq = 100
            for i in range(args.n + 5):  # the first 5 rounds warm up
                t = time.perf_counter()
                g._request("PING")
                d = time.perf_counter() - t

                seq += 1
                f = pr.encode(seq, "PING")
                t = time.perf_counter()
                raw.write(f)
                read_reply(raw, f"${seq},ACK".encode())
                r = time.perf_counter() - t

                t = time.perf_counter()
                echo.write(frame)
                read_reply(echo, frame[:-1])
                e = time.perf_counter() - t
                if i >= 5:
                    times["driver"].append(d), times["raw"].append(r), times["echo"].append(e)
        finally:
            g.close()
            raw.close()
            echo.close()
            echo_close()

    print(f"Mag-Gripper command round trip (PING -> ACK), {args.n} each, interleaved")
    print(f"{'link':<8}{'median ms':>11}{'min ms':>9}{'max ms':>9}")
    med = {}
    for k, v in times.items():
        med[k] = statistics.median(v)
        print(f"{k:<8}{1e3 * med[k]:>11.3f}{1e3 * min(v):>9.3f}{1e3 * max(v):>9.3f}")
    wire = (len(frame) + len(b"$1,ACK,PING,MG1*40\n")) * 10 / 115200
    print(f"ratio driver/raw  {med['driver'] / med['raw']:.2f}")
    print(f"ratio driver/echo {med['driver'] / med['echo']:.1f}")
    print(f"(115200 baud 8N1 alone: {1e3 * wire:.2f} ms for the frame and its ACK)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

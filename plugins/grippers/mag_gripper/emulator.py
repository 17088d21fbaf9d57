"""The emulated Mag-Gripper: the real firmware in simavr behind a pty, built and started for tests and benchmarks.

``build(out_dir)`` runs ``make`` on ``devices/mag_gripper`` (avr-gcc for the
firmware, gcc + libsimavr for the harness); ``Emulator`` starts the harness,
reads the pty's name from its first line, and speaks its control channel
(contact force, link drop, pin states). ``missing_tools()`` names what a
machine lacks to do it.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
SOURCES = ROOT / "devices" / "mag_gripper"


def missing_tools() -> list[str]:
    """What this machine lacks to build and run the emulated firmware (empty when it has it all)."""
    missing = [t for t in ("make", "avr-gcc", "cc", "pkg-config") if shutil.which(t) is None]
    if not (SOURCES / "Makefile").is_file():  # an installed wheel has the plugin, not the C sources
        missing.append("the firmware sources (devices/mag_gripper/ of a softlab source checkout)")
    if shutil.which("avr-gcc") and subprocess.run(
            ["avr-gcc", "-mmcu=atmega328p", "-E", "-x", "c", "-", "-o", "/dev/null"], input="#include <avr/io.h>\n",
            capture_output=True, text=True).returncode != 0:
        missing.append("avr-libc")
    if shutil.which("pkg-config"):
        for pc in ("simavr", "libelf"):
            if subprocess.run(["pkg-config", "--exists", pc]).returncode != 0:
                missing.append({"simavr": "libsimavr-dev", "libelf": "libelf-dev"}[pc])
    return missing


def build(out_dir: Path) -> tuple[Path, Path]:
    """(firmware ELF, harness executable), built into ``out_dir``; RuntimeError with make's output on failure."""
    out_dir.mkdir(parents=True, exist_ok=True)
    res = subprocess.run(["make", "-s", "-C", str(SOURCES), f"BUILD={out_dir}"], capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"building the Mag-Gripper firmware failed:\n{res.stdout}{res.stderr}")
    return out_dir / "mag_gripper.elf", out_dir / "mag_gripper_sim"


class Emulator:
    """A running harness: ``port`` is the pty a driver opens; ``force``, ``drop`` and ``pins`` are the plant's side."""

    def __init__(self, elf: Path, harness: Path):
        self.proc = subprocess.Popen([str(harness), str(elf)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.DEVNULL, text=True, bufsize=1)
        first = self.proc.stdout.readline().split()
        if len(first) != 2 or first[0] != "pty":
            self.stop()
            raise RuntimeError(f"the harness did not name its pty: {first!r}")
        self.port = first[1]

    def _ask(self, line: str) -> str:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        answer = self.proc.stdout.readline().strip()
        if answer.startswith("error") or not answer:
            raise RuntimeError(f"harness: {line!r} -> {answer!r}")
        return answer

    def force(self, newtons: float) -> None:
        self._ask(f"force {newtons}")

    def pot(self, counts: int) -> None:
        self._ask(f"pot {counts}")

    def drop(self, dropped: bool = True) -> None:
        self._ask(f"drop {1 if dropped else 0}")

    def pins(self) -> dict[str, float]:
        """The plant's state: t (s, simulated), x (stroke 0..1), pot, in1, in2, mag, led, force, drop, rx, tx."""
        return {k: float(v) for k, v in (kv.split("=") for kv in self._ask("get").split())}

    def stop(self) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write("quit\n")
                self.proc.stdin.flush()
                self.proc.wait(2)
            except Exception:
                self.proc.kill()
                self.proc.wait(2)

    def __enter__(self) -> "Emulator":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

"""Fixtures of the ch. 3 tests: the Mag-Gripper firmware built once per session and run in simavr per test.

Outside CI the firmware tests skip, with the reason, when avr-gcc, avr-libc,
simavr's headers or libelf are missing (``scripts/setup.sh`` installs them
where it can); under CI (env ``CI`` set) they fail instead: they must run.
"""

import fcntl
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "build" / "mag_gripper"  # git-ignored (build/)


@pytest.fixture(scope="session")
def firmware():
    from softlab_plugins.grippers.mag_gripper import emulator

    from .toolchain import require_tools

    require_tools(emulator.missing_tools(), os.environ)
    BUILD.mkdir(parents=True, exist_ok=True)
    with open(BUILD / ".lock", "w") as lock:  # two pytest processes never run make in the same folder at once
        fcntl.flock(lock, fcntl.LOCK_EX)
        return emulator.build(BUILD)


@pytest.fixture
def emu(firmware):
    from softlab_plugins.grippers.mag_gripper.emulator import Emulator

    with Emulator(*firmware) as e:
        yield e


@pytest.fixture
def gripper(emu):
    from softlab_plugins.grippers.mag_gripper.real import SerialMagGripper

    g = SerialMagGripper(emu.port, timeout=1.0)
    yield g
    g.close()

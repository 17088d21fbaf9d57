"""Fixtures of the capture-page tests: a capture device on a free port, a headless Chromium (Debian's package).

Outside CI the browser tests skip, saying why, when `chromium` is missing; under CI (env CI set) they fail:
scripts/setup.sh installs the package there.
"""

import os

import pytest

from softlab_plugins.sensors.touchscreen.browser import Browser, chromium_path
from softlab_plugins.sensors.touchscreen.plugin import TouchscreenOptions
from softlab_plugins.sensors.touchscreen.real import RealTouchscreen


def need_chromium() -> str:
    exe = chromium_path()
    if exe:
        return exe
    if os.environ.get("CI"):
        pytest.fail("chromium is not installed: under CI the capture page's browser tests must run "
                    "(Debian package chromium; scripts/setup.sh installs it)")
    pytest.skip("chromium is not installed (Debian: apt-get install chromium; scripts/setup.sh installs it): "
                "the capture page's browser tests run under CI")


@pytest.fixture(scope="module")
def browser():
    b = Browser(need_chromium())
    yield b
    b.close()


@pytest.fixture
def device():
    d = RealTouchscreen(TouchscreenOptions(port=0, announce=False, reconnect_s=30))
    yield d
    d.close()

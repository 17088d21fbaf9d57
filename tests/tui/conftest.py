"""TUI test helpers: the fake engine on sys.path, and the screen's text as a terminal would show it."""

import os
import sys

import pytest

HERE = os.path.dirname(__file__)
if HERE not in sys.path:
    sys.path.insert(0, HERE)


def screen_text(app) -> str:
    """Every character on the app's current screen (modal screens included), one line per row."""
    strips = app.screen._compositor.render_strips()
    return "\n".join("".join(seg.text for seg in strip) for strip in strips)


@pytest.fixture
def text_of():
    return screen_text

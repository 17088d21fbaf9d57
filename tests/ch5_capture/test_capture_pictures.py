"""What the participant sees, checked on screenshots (headless Chromium): the blue start dot on the figure,
the white start circle 380 px below it, the trace drawn on the figure, the CIAO box; and the docs show
every task page at phone and tablet sizes with pictures that exist."""

import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from softlab_plugins.methods.fingerpen.figures import figure
from softlab_plugins.sensors.touchscreen.pictures import PICTURE_SIZES, TASKS, half_trace, picture_name, take

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "ch5_capture.md"
BLUE, WHITE, TRACE, FIGURE = (47, 111, 255), (255, 255, 255), (255, 176, 0), (154, 154, 154)


def near(img, x, y, colour, r=2, tol=40):
    """Some pixel within r px of (x, y) has the colour (each channel within tol)."""
    a = np.asarray(img.convert("RGB"), int)[int(y) - r:int(y) + r + 1, int(x) - r:int(x) + r + 1]
    return bool(np.any(np.all(np.abs(a - np.array(colour)) <= tol, axis=-1)))


@pytest.mark.parametrize("size", sorted(PICTURE_SIZES))
def test_the_task_pages_show_what_the_participant_needs(browser, tmp_path, size):
    (shot_trace, shot_word) = take(tmp_path, browser, tasks=("triangle", "ciao"), sizes={size: PICTURE_SIZES[size]})
    w, h, _ = PICTURE_SIZES[size]
    left, top = (w - 390) / 2, (h - 844) / 2  # the figures' canvas, centred, at its CSS size
    img = Image.open(shot_trace)
    assert img.size == (w, h)
    sx, sy = figure("triangle").strokes[0][0]
    assert near(img, left + sx, top + sy, BLUE)  # the figure's start: blue dot
    assert near(img, left + sx + 14, top + sy + 380, WHITE) and near(img, left + sx - 14, top + sy + 380, WHITE)
    assert not near(img, left + sx, top + sy + 380, WHITE, r=3)  # a circle, hollow
    traced = half_trace("triangle")[0][len(half_trace("triangle")[0]) // 2] - (0, 380)
    assert near(img, left + traced[0], top + traced[1], TRACE)  # the trace on the figure, not under the finger
    assert not near(img, left + traced[0], top + traced[1] + 380, TRACE, r=4)
    untraced = figure("triangle").strokes[0][-40]
    assert near(img, left + untraced[0], top + untraced[1], FIGURE) and not near(img, left + untraced[0],
                                                                                top + untraced[1], TRACE)
    img = Image.open(shot_word)
    bx, by, bw, bh = figure("ciao").box
    assert near(img, left + bx, top + by + bh / 2, (240, 240, 240))  # the box's edge
    assert near(img, left + bx + bw, top + by + bh / 2, (240, 240, 240))
    c = half_trace("ciao")[0][0]
    assert near(img, left + c[0], top + c[1], TRACE, r=3)


def test_the_docs_show_every_task_page_at_both_sizes_and_the_pictures_exist():
    text = DOC.read_text()
    refs = re.findall(r"\]\((pictures/[^)]+\.png)\)", text)
    assert refs, "docs/ch5_capture.md shows no picture"
    for ref in refs:
        assert (DOC.parent / ref).is_file(), f"{ref} is referenced by docs/ch5_capture.md and missing"
    for task in TASKS:
        for size in PICTURE_SIZES:
            assert f"pictures/{picture_name(task, size)}" in refs, f"{task} at {size} size is not in the docs"

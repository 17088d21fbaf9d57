"""Screenshots of every task page of the capture page, at phone and tablet sizes, for the docs.

``python -m softlab_plugins.sensors.touchscreen.pictures OUT_DIR`` writes
``capture_<task>_<size>.png`` for each task (the "CIAO" box, each figure's
displaced copy) with a scripted finger's trace half-way through, as a
participant sees it. Needs Debian's ``chromium`` (``browser.py``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

#: the task pages: the word's box, then the figures of the displaced-copy task (evaluation, training)
TASKS = ("ciao", "triangle", "quadrangle", "ellipse", "puzzle", "house", "three", "boat")
#: CSS px wide, tall, and a device pixel ratio of 1 (the docs' pictures stay small)
PICTURE_SIZES = {"phone": (390, 844, 1.0), "tablet": (820, 1180, 1.0)}
DISPLACEMENT = (0.0, 380.0)


def picture_name(task: str, size: str) -> str:
    return f"capture_{task}_{size}.png"


def half_trace(task: str) -> list[np.ndarray]:
    """Where the scripted finger goes (figure px): the first strokes of the word, half of a figure."""
    from softlab_plugins.methods.fingerpen.figures import figure

    fig = figure(task)
    if fig.kind == "word":
        return [np.asarray(s, float)[::12] for s in fig.strokes[:2]]
    s = np.asarray(fig.strokes[0], float)
    return [s[: len(s) // 2: 12] + DISPLACEMENT]


def take(out_dir: Path, browser, tasks=TASKS, sizes=PICTURE_SIZES) -> list[Path]:
    """One screenshot per (task, size) into ``out_dir``; the files written."""
    from softlab.hardware.clock import WallClock
    from softlab_plugins.sensors.touchscreen.browser import canvas_geometry, to_client
    from softlab_plugins.sensors.touchscreen.plugin import TouchscreenOptions
    from softlab_plugins.sensors.touchscreen.real import RealTouchscreen

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    device = RealTouchscreen(TouchscreenOptions(port=0, announce=False))
    try:
        for size, dims in sizes.items():
            page = browser.new_page(dims)
            try:
                page.goto(device.url)
                for task in tasks:
                    device.present({"figure": task, "offset": DISPLACEMENT}, WallClock())
                    page.wait("document.body.getAttribute('data-trial') === "
                              f"{_js(device.shown)}")
                    geom = canvas_geometry(page)
                    for stroke in half_trace(task):
                        page.stroke([to_client(geom, x, y) for x, y in np.round(stroke, 1)])
                    page.wait("document.getElementById('done').disabled === false")
                    written.append(page.screenshot(out_dir / picture_name(task, size)))
                    device.poll()
            finally:
                page.close()
    finally:
        device.close()
    return written


def _js(s: str) -> str:
    import json

    return json.dumps(s)


def main(argv: list[str] | None = None) -> int:
    from softlab_plugins.sensors.touchscreen.browser import Browser

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        sys.stderr.write("usage: python -m softlab_plugins.sensors.touchscreen.pictures OUT_DIR\n")
        return 2
    with Browser() as b:
        for p in take(Path(args[0]), b):
            print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

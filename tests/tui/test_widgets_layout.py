"""What the monitor's widgets draw, at 80 and 160 columns: the success table uses the width it has, plots
carry a time axis in seconds and a legend naming each series with its unit, lines stay unbroken."""

import numpy as np
import pytest

from conftest import screen_text
from fakes import FakeHandle
from softlab.tui.app import SoftlabApp
from softlab.tui.braille import braille_grid
from softlab.tui.model import CellRow
from softlab.tui.sources import LiveSource
from softlab.tui.widgets.cells import SuccessTable
from softlab.tui.widgets.plot import _units, nice_step, time_axis

LONG = [CellRow("characterization", f"controller={c} [{k}],task={t}", 5, 5, 5, 5)
        for t in "xyz" for c, k in (("sp", "V"), ("ep", "I"))]


def test_success_table_at_160_columns_cuts_nothing_and_adds_a_rate():
    t = SuccessTable()
    t.show(LONG + [CellRow("test", "controller=sp [V],task=x", 3, 4, 4, 5)])
    phase, cell, ok, rate, done = t._widths(120)
    assert phase == len("characterization") and cell >= len("controller=sp [V],task=x")
    assert t.rows[-1][3] == "75%"


def test_one_phase_needs_no_phase_column_and_narrow_tables_shorten_the_phase_first():
    t = SuccessTable()
    t.show(LONG)
    assert t._widths(60)[0] == 0  # one phase: the status panel names it
    t.show(LONG + [CellRow("test", "controller=sp [V],task=x", 3, 4, 4, 5)])
    phase, cell, *_ = t._widths(40)
    assert 5 <= phase < len("characterization") and cell >= 4


def test_time_axis_ticks_in_seconds_at_their_columns():
    line = time_axis(14.0, 16.0, 60, 5)
    assert len(line) == 60 and line.endswith("t (s)")
    ticks = [i for i, ch in enumerate(line) if ch == "┴"]
    assert len(ticks) >= 3
    labels = [line[i + 1:].split("─")[0] for i in ticks]
    assert labels[0] == "14.0" and all(float(x) > 13.9 for x in labels)
    # a tick sits where its time falls on the plot's columns
    v = float(labels[1])
    assert ticks[1] == 5 + round((v - 14.0) / 2.0 * 54)
    assert nice_step(2.0, 4) == 0.5 and nice_step(640.0, 10) == 100.0


def test_units_come_from_the_stream_description_when_unambiguous():
    assert _units("plate force (N)", 3) == ["N", "N", "N"]
    assert _units("position (m), angle (rad)", 2) == ["m", "rad"]
    assert _units("plate position (m) and rotation vector (rad)", 6) == [None] * 6
    assert _units("", 2) == [None, None]


def test_wide_plot_line_has_no_blank_cells_between_sparse_samples():
    t = np.linspace(0.0, 1.0, 20)
    codes, _, _ = braille_grid(t, [np.sin(6 * t)], 150, 4)
    filled = [any(codes[r][c] for r in range(4)) for c in range(150)]
    assert all(filled)


@pytest.mark.parametrize("size", [(80, 24), (160, 40)])
async def test_operator_view_labels_its_plot(size):
    h = FakeHandle()
    app = SoftlabApp(LiveSource(h), participant_view=False)
    async with app.run_test(size=size) as pilot:
        h.run_start()
        h.trial(0, success=True)
        h.trial(1, success=False)
        app.refresh_model()
        await pilot.pause()
        text = screen_text(app)
        assert "ft plate force (N)" in text and "■ fx (N)" in text and "■ fz (N)" in text
        assert "t (s)" in text and "┴" in text
        assert "ok rate done" in text and "100%" in text and "0%" in text
        if size[0] >= 160:
            assert "…" not in text  # nothing cut: phases, cells and the status panel all fit

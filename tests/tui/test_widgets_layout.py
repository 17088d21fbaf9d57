"""What the monitor's widgets draw, at 80 and 160 columns: the success table shows every header and every
label whole (wrapping, never cutting), coloured rates and the Wilson interval; plots carry y ticks, a fixed
time window in seconds, a legend with each series' latest value and unit; the operator picks the plots."""

import math
import re

import numpy as np
import pytest

from conftest import screen_text
from fakes import FakeHandle
from softlab.analysis.tables import wilson_interval
from softlab.api import TrialSpec
from softlab.tui.app import SoftlabApp
from softlab.tui.braille import braille_grid
from softlab.tui.model import CellRow
from softlab.tui.screens import StreamsScreen
from softlab.tui.sources import LiveSource
from softlab.tui.widgets.cells import HEADERS, SuccessTable, interval_text, rate_class, wrap
from softlab.tui.widgets.plot import _units, nice_step, nice_up, time_axis, time_window, units_for, y_ticks

PHASES = ("characterization", "participant_training")


def long_schedule() -> list[TrialSpec]:
    """The shape that was cut at 160 columns: long phase names, cells of two variables with codes."""
    out = []
    for phase in PHASES:
        for task in ("lift_and_place", "slide"):
            for controller, code in (("single_patch", "V"), ("extended_patch", "I")):
                out.append(TrialSpec(len(out), phase, "P01", {"controller": controller, "task": task},
                                     {"controller": code}, seed=len(out)))
    return out


@pytest.mark.parametrize("size", [(80, 24), (160, 40)])
async def test_success_table_shows_every_header_and_label_whole(size):
    h = FakeHandle()
    h.schedule = long_schedule()
    app = SoftlabApp(LiveSource(h), participant_view=False)
    async with app.run_test(size=size) as pilot:
        h.run_start()
        for i in range(5):
            h.trial(i, success=i % 2 == 0, samples=False)
        app.refresh_model()
        await pilot.pause()
        text = screen_text(app)
        table = app.run_screen.query_one("#cells", SuccessTable)
        drawn = table.text_lines(table.size.width)
        assert "…" not in text
        assert drawn[0].split() == ["cell", "ok", "rate", "95%", "CI", "done"]
        for line in drawn[0:1] + [ln for ln in drawn if ln.strip() in PHASES]:
            assert line in text  # the header and the phase headings are on screen as drawn
        for phase in PHASES:
            assert phase in drawn
        # every label's characters are drawn, in order, over one or more lines, each of them on screen
        parts: dict[int, list[str]] = {}
        for kind, payload in table.lines(table.size.width):
            if kind == "row":
                parts.setdefault(payload[0], []).append(payload[1])
        assert len(parts) == len(table.rows) == len(app.model.cell_rows())
        for i, row in enumerate(table.rows):  # the whole table (the widget's window scrolls over it)
            assert "".join(parts[i]).replace(" ", "") == row[1].replace(" ", "")
        visible = [table.render_line(y).text.rstrip() for y in range(table.size.height)]
        assert sum(bool(line) for line in visible) >= 7 and all(line in text for line in visible)
        # the status panel wraps too: the condition's every character is on screen
        words = [w for w in re.split(r"[ ,=]+", app.model.operator_condition()) if w]
        assert len(words) >= 4 and all(word in text for word in words)
        if size[0] >= 160:
            assert all(row.label in text for row in app.model.cell_rows())  # room enough: one line each


def test_wrap_breaks_at_commas_and_spaces_and_keeps_every_character():
    label = "controller=extended_patch [I],task=lift_and_place"
    assert wrap(label, 60) == [label]
    assert wrap(label, 20) == ["controller=", "extended_patch [I],", "task=lift_and_place"]
    assert wrap("characterization", 6) == ["charac", "teriza", "tion"]  # one long word: broken, not cut
    assert all(len(line) <= 20 for line in wrap(label, 20))


def test_rates_are_coloured_and_carry_the_wilson_interval_the_cli_prints():
    t = SuccessTable()
    t.show([CellRow("test", "a", 9, 10, 10, 10), CellRow("test", "b", 3, 5, 5, 5), CellRow("test", "c", 1, 4, 4, 4),
            CellRow("test", "d", 0, 0, 1, 4)])
    assert [r[7] for r in t.rows] == ["good", "fair", "poor", None]
    assert rate_class(0.8) == "good" and rate_class(0.5) == "fair" and rate_class(0.49) == "poor"
    lo, hi = wilson_interval(9, 10)
    assert t.rows[0][4] == f"{100 * lo:.0f}–{100 * hi:.0f}" == "60–98"
    assert t.rows[3][2:5] == ("-", "-", "-") and interval_text(0, 0) == "-"
    # the rate's segment is drawn in its colour
    strips = [t._strip(y, 40, 6) for y in range(1, 4)]
    colours = [next(s.style.color.name for s in strip if s.text.strip().endswith("%")) for strip in strips]
    assert colours == ["#98c379", "#e5c07b", "#e06c75"]


def test_a_table_with_one_phase_has_no_phase_headings():
    t = SuccessTable()
    t.show([CellRow("test", "a", 1, 1, 1, 1), CellRow("test", "b", 0, 1, 1, 1)])
    assert [kind for kind, _ in t.lines(40)] == ["row", "row"]
    t.show([CellRow("training", "a", 1, 1, 1, 1), CellRow("test", "a", 0, 1, 1, 1)])
    assert [kind for kind, _ in t.lines(40)] == ["phase", "row", "phase", "row"]
    assert HEADERS[3] in t.text_lines(40)[0]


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
    assert time_axis(0.0, 5.0, 40, 5, left="N").startswith("   N ┴0")  # the y unit in the gutter


def test_the_time_window_is_fixed_fills_from_the_left_then_scrolls():
    assert time_window(np.array([2.0, 3.0]), 5.0) == (2.0, 7.0)
    assert time_window(np.array([2.0, 9.5]), 5.0) == (4.5, 9.5)
    assert time_window(np.empty(0), 5.0) == (0.0, 5.0)
    assert [nice_up(x) for x in (0.4, 0.5, 1.2, 3.0, 7.0)] == [0.5, 0.5, 2.0, 5.0, 10.0]


def test_the_span_shown_covers_the_longest_trial_and_never_shrinks():
    from softlab.tui.widgets.plot import StreamPlot

    plot = StreamPlot("ft", window_s=5.0)
    spans = []
    for t0, length in ((0.0, 0.4), (0.4, 0.2), (0.6, 1.5), (2.1, 9.0), (11.1, 0.3)):
        t = np.linspace(t0, t0 + length, 50)
        plot.set_data(["t", "fx"], np.column_stack([t, np.sin(t)]))
        spans.append(plot._span())
    assert spans == [0.5, 0.5, 2.0, 5.0, 5.0]
    assert plot._window_rows()[0, 0] >= 11.1  # the last trial's rows only (the feed keeps one trial)


@pytest.mark.parametrize("lo,hi,rows", [(-0.93, 0.97, 4), (0.0, 1234.0, 3), (7.2, 7.2, 4), (-3e-4, 1e-4, 5)])
def test_y_ticks_are_round_values_covering_the_data(lo, hi, rows):
    (y0, y1), ticks = y_ticks(lo, hi, rows)
    assert y0 <= lo and y1 >= hi and y1 > y0
    assert ticks[0][0] == 0 and ticks[-1][0] == rows - 1
    assert float(ticks[0][1]) == pytest.approx(y1) and float(ticks[-1][1]) == pytest.approx(y0)
    step = nice_step(y1 - y0, rows)
    for _, label in ticks:  # every label a whole number of steps
        k = float(label) / step
        assert abs(k - round(k)) < 1e-6
    assert len({r for r, _ in ticks}) == len(ticks)


def test_units_come_from_the_declaration_else_the_description_when_unambiguous():
    assert _units("plate force (N)", 3) == ["N", "N", "N"]
    assert _units("position (m), angle (rad)", 2) == ["m", "rad"]
    assert _units("F/T reading at the patch centre, plate frame (N, N·m)", 6) == ["N"] * 3 + ["N·m"] * 3
    assert _units("plate position (m) and rotation vector (rad)", 6) == [None] * 6
    assert _units("reference points t (s), <point>_x/_y/_z (m, wrist frame)", 9) == [None] * 9
    assert _units("", 2) == [None, None]
    # a declared mapping wins, and a column it does not name is plain
    assert units_for(["fx", "mx", "n"], {"fx": "N", "mx": "N·m"}, "wrench (kN)") == ["N", "N·m", None]
    assert units_for(["fx"], {}, "wrench (kN)") == ["kN"]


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
        plot = app.run_screen.query_one("#plot-ft")
        last = plot.rows[-1]
        legend = f"ft ■ fx {last[1]:.3g} N  ■ fy {last[2]:.3g} N  ■ fz {last[3]:.3g} N  plate force (N)"
        assert legend in text
        assert "t (s)" in text and "┴" in text and "┤" in text
        # the x axis spans the trials' 2 s (the 1-2-5 span covering the longest trial, under 5 s): trial 1's
        # samples run from 2 s to 4 s
        axis = next(line for line in text.splitlines() if line.rstrip().endswith("t (s)"))
        ticks = [float(x) for x in re.findall(r"┴([\d.]+)", axis)]
        assert ticks[0] == 2.0 and 3.4 <= ticks[-1] <= 4.0 and axis.lstrip().startswith("N ")
        assert "cell" in text and "95% CI" in text and "100%" in text and "0%" in text
        assert "…" not in text


async def test_the_operator_picks_which_streams_are_plotted():
    h = FakeHandle()
    app = SoftlabApp(LiveSource(h), participant_view=False)
    async with app.run_test(size=(80, 24)) as pilot:
        h.run_start()
        h.trial(0, success=True)
        data = np.column_stack([np.linspace(0, 2, 50), np.linspace(0, 1, 50)])
        h.publish("samples", index=0, attempt=0, stream="grip", columns=["t", "width"], data=data)
        app.refresh_model()
        await pilot.pause()
        plots = app.run_screen.query_one("#plots")
        assert plots.names() == ["ft", "grip"] and plots.shown() == {"ft", "grip"}
        await pilot.press("t")
        assert isinstance(app.screen, StreamsScreen)
        await pilot.press("escape")  # leaves it as it was
        assert plots.shown() == {"ft", "grip"}
        await pilot.press("t", "space", "enter")  # the first (ft) off
        await pilot.pause()
        assert plots.shown() == {"grip"}
        assert not app.run_screen.query_one("#plot-ft").display
        text = screen_text(app)
        assert "grip ■ width" in text and "■ fx" not in text
        await pilot.press("t", "space", "enter")  # and back on
        assert plots.shown() == {"ft", "grip"}
        assert math.isfinite(float(plots.plots["grip"].legend()[0][0].split()[1]))


def test_the_legend_gives_each_series_its_latest_value_and_declared_unit():
    from softlab.tui.widgets.plot import StreamPlot

    plot = StreamPlot("ft", "plate force (N)", units={"fx": "kN"})
    rows = np.array([[0.0, 1.0, 2.0], [0.1, 0.25, np.nan], [0.2, 0.5, np.nan]])
    plot.set_data(["t", "fx", "fy"], rows)
    # the declared mapping wins over the description; fy's latest finite value is its first
    assert [text for text, _ in plot.legend()] == ["fx 0.5 kN", "fy 2"]


async def test_a_wrapped_status_line_keeps_its_height_so_trials_do_not_relayout_the_screen():
    """Conditions of alternating lengths (one wraps, the next does not) must not re-lay out the screen at
    every trial: a status line grows when it must and never shrinks."""
    h = FakeHandle(blinded=False)
    long = "extended_patch_on_the_far_corner_of_the_plate"  # wraps in the 35 columns of the panel
    h.schedule = [TrialSpec(i, "test", "P01", {"method": long if i % 2 == 0 else "sp"}, {}, seed=i)
                  for i in range(4)]
    app = SoftlabApp(LiveSource(h), participant_view=False)
    async with app.run_test(size=(80, 24)) as pilot:
        h.run_start()
        cond = app.run_screen.query_one("#cond")
        heights = []
        for i in range(4):
            h.publish("trial-start", index=i, attempt=0, spec=h.schedule[i].to_dict())
            app.refresh_model()
            await pilot.pause()
            heights.append(cond.styles.height.value)
            h.publish("trial-stop", index=i, attempt=0, status="done", success=True, outcome="", metrics={},
                      notes="", data={})
        assert heights[0] > 1 and heights == [heights[0]] * 4  # "sp" fits on one line, yet its line stays
        words = [w for w in re.split(r"[ ,=]+", app.model.operator_condition()) if w]
        assert all(word in screen_text(app) for word in words)

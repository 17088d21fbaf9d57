"""Braille rasterisation: known dot patterns (Unicode braille: dots 1-2-3-7 left column, 4-5-6-8 right)."""

import numpy as np

from softlab.tui.braille import BRAILLE_BASE, braille_grid, braille_text, nice_range


def test_top_and_bottom_rows_map_to_the_right_dots():
    """A series at the top of the range lights dots 1 and 4 (0x01|0x08) of the top row's cells; at the bottom,
    dots 7 and 8 (0x40|0x80) of the bottom row's cells (Unicode Standard, Braille Patterns block)."""
    t = np.linspace(0.0, 1.0, 8)
    top = np.ones(8)
    codes, owner, _ = braille_grid(t, [top], width=4, height=2, y_range=(0.0, 1.0))
    assert codes[0] == [0x09, 0x09, 0x09, 0x09]
    assert codes[1] == [0, 0, 0, 0]
    codes, _, _ = braille_grid(t, [np.zeros(8)], width=4, height=2, y_range=(0.0, 1.0))
    assert codes[1] == [0xC0, 0xC0, 0xC0, 0xC0]
    assert braille_text(codes)[1] == chr(BRAILLE_BASE + 0xC0) * 4


def test_a_jump_is_drawn_as_a_vertical_run_and_owners_are_tracked():
    """From the bottom to the top between two adjacent x dots: every dot row in between is lit."""
    t = np.array([0.0, 1.0])
    codes, owner, _ = braille_grid(t, [np.array([0.0, 1.0])], width=1, height=1, y_range=(0.0, 1.0))
    # x dot 0 holds the bottom dot (7 = 0x40); x dot 1 the whole right column (4, 5, 6, 8)
    assert codes[0][0] == 0x40 | 0x08 | 0x10 | 0x20 | 0x80
    codes, owner, _ = braille_grid(t, [np.zeros(2), np.ones(2)], width=1, height=2, y_range=(0.0, 1.0))
    assert owner[0][0] == 1 and owner[1][0] == 0 and owner[0][0] != -1


def test_nan_gaps_and_flat_ranges():
    t = np.arange(4.0)
    codes, _, _ = braille_grid(t, [np.array([np.nan] * 4)], width=2, height=1)
    assert codes == [[0, 0]]
    assert nice_range(2.0, 2.0) == (1.8, 2.2)
    assert nice_range(0.0, 0.0) == (-1.0, 1.0)

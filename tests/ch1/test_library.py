"""Closure libraries and the selection of a closure for an object (thesis §1.2.2, Table 1.1)."""

import numpy as np
import pytest

from softlab.errors import SoftlabError
from softlab_plugins.methods.closure_signature.library import (
    OBJECTS, Closure, cs_size, object_size, select_closure,
)


def closure(name, kind, aperture):
    return Closure("h", name, kind, np.array([1.0, 0, 0]), np.zeros(3), aperture, aperture / 4)


LIB = [closure("heavy_wrap", "power", 0.12), closure("precision", "precision", 0.05)]


def test_thesis_rule_on_table_1_1():
    """Thesis §1.3: the first 11 objects of Table 1.1 were grasped with heavy wraps (Exp. 1, 2),
    the small cube, Lego Duplo, strawberry and small vial with lateral pinch / precision (Exp. 3)."""
    names = list(OBJECTS)
    for name in names[:11]:
        assert select_closure(LIB, object_size(name), rule="thesis")[0].name == "heavy_wrap", name
    for name in names[11:]:
        assert select_closure(LIB, object_size(name), rule="thesis")[0].name == "precision", name


def test_size_rule_picks_the_closest_aperture_above_the_object():
    three = LIB + [closure("mid", "pinch", 0.08)]
    assert select_closure(three, 0.03)[0].name == "precision"
    assert select_closure(three, 0.06)[0].name == "mid"
    assert select_closure(three, 0.10)[0].name == "heavy_wrap"
    best, warnings = select_closure(three, 0.30)
    assert best.name == "heavy_wrap" and "no closure opens" in warnings[0]


def test_cs_size_is_the_extent_of_the_initial_points_along_v_cs():
    pts = np.array([[0.0, 0.0, 0.0], [0.05, 0.3, 0.0], [0.12, -0.1, 0.2]])
    assert np.isclose(cs_size(pts, [1, 0, 0]), 0.12)
    assert np.isclose(cs_size(pts, [0, 2, 0]), 0.4)


def test_bad_names_and_sizes_are_clear_errors():
    with pytest.raises(SoftlabError, match="did you mean 'small_cube'"):
        object_size("small_cub")
    with pytest.raises(SoftlabError):
        select_closure(LIB, -1)
    with pytest.raises(SoftlabError, match="rule"):
        select_closure(LIB, 0.1, rule="biggest")

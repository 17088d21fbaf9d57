"""Numbers at the file boundary: no NaN or infinity from any file, no boolean where a number is meant.

A NaN compares false with everything: as a limit it switched the check off
(``workspace_min: [.nan, .nan, .nan]`` validated and the arm left the box).
So the YAML reader refuses non-finite numbers wherever they appear, and a
boolean given for a number (``rate_hz: true`` silently ran at 1 Hz) is a
located problem too.
"""

import pytest
from fakes_protocol import GOOD

from softlab.errors import ProtocolError
from softlab.protocol.loader import load_protocol
from softlab.protocol.yamlsrc import parse


def problems_of(text, pm):
    with pytest.raises(ProtocolError) as exc:
        load_protocol("p.yaml", pm=pm, text=text)
    return exc.value.problems


@pytest.mark.parametrize("spelling", [".nan", ".NaN", ".inf", "-.inf", "+.Inf", "1e999", "-1e400"])
def test_the_reader_refuses_non_finite_numbers_with_their_location(spelling):
    src, probs = parse(f"a:\n  b: [1, {spelling}]\n", "f.yaml")
    assert len(probs) == 1
    p = probs[0]
    assert (p.where.file, p.where.line, p.where.column, p.where.key_path) == ("f.yaml", 2, 10, "a.b[1]")
    assert "finite" in p.message and "leave the key out" in p.hint


@pytest.mark.parametrize("key, text", [
    ("workspace_min", "safety: {workspace_min: [.nan, .nan, .nan], workspace_max: [1, 1, 1]}\n"),
    ("max_linear_velocity", "safety: {max_linear_velocity: .inf}\n"),
    ("max_force", "safety: {max_force: .nan}\n"),
])
def test_a_non_finite_safety_limit_is_a_validation_error_reported_once(pm, key, text):
    probs = problems_of(GOOD + text, pm)
    mine = [p for p in probs if p.where.key_path.startswith(f"safety.{key}")]
    assert mine, probs
    assert all("finite" in p.message for p in mine)
    # the schema does not repeat the same value as "null"
    assert len({p.where.key_path for p in mine}) == len(mine)


def test_a_non_finite_plugin_option_is_refused(pm):
    probs = problems_of(GOOD.replace("f_max: 8", "f_max: .inf"), pm)
    assert [p.where.key_path for p in probs] == ["method.options.f_max"]


@pytest.mark.parametrize("old, new, path", [
    ("f_max: 8", "f_max: true", "method.options.f_max"),                 # plugin Options
    ("rate_hz: 500}}\nworld", "rate_hz: false}}\nworld", "rig.devices.ft.options.rate_hz"),
    ("streams: {wrench: {rate_hz: 500}}", "streams: {wrench: {rate_hz: true}}", "streams.wrench.rate_hz"),
    ("seed: 7", "seed: true", "seed"),
    ("repetitions: 2", "repetitions: true", "phases[0].repetitions"),
])
def test_a_boolean_where_a_number_is_meant_is_a_located_problem(pm, old, new, path):
    assert old in GOOD
    probs = problems_of(GOOD.replace(old, new), pm)
    hits = [p for p in probs if p.where.key_path == path]
    assert hits and "boolean where a number is meant" in hits[0].message, probs


def test_a_boolean_in_a_list_of_numbers_is_refused(pm):
    probs = problems_of(GOOD + "safety: {workspace_min: [0, 0, true], workspace_max: [2, 2, 2]}\n", pm)
    assert [p.where.key_path for p in probs] == ["safety.workspace_min[2]"]


def test_booleans_stay_fine_where_a_boolean_is_meant(pm):
    text = GOOD.replace("method: {levels: [EP, SP]}", "method: {levels: [EP, SP], between: false}")
    load_protocol("p.yaml", pm=pm, text=text)


@pytest.mark.parametrize("field, value", [("max_force", float("nan")), ("max_linear_velocity", float("inf")),
                                          ("workspace_min", [0.0, float("nan"), 0.0])])
def test_limits_built_in_python_refuse_non_finite_values_too(field, value):
    from pydantic import ValidationError

    from softlab.protocol.schema import Limits

    kw = {field: value}
    if field == "workspace_min":
        kw["workspace_max"] = [1.0, 1.0, 1.0]
    with pytest.raises(ValidationError):
        Limits(**kw)

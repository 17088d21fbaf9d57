"""Declared metric names: `validate` catches a criterion on a metric nobody produces, and the built-in
methods and metric plugins declare every metric they actually record (checked on real trials)."""

from dataclasses import replace
from pathlib import Path

import pytest

from softlab.errors import ProtocolError
from softlab.plugins import get_plugin_manager
from softlab.protocol.loader import load_protocol
from softlab.protocol.schedule import expand

ROOT = Path(__file__).resolve().parents[2]


def _declared(loaded, pm):
    names = set(pm.get("method", loaded.protocol.method.plugin).cls.metric_names(loaded.method_options))
    for ref, opts in zip(loaded.protocol.metrics, loaded.metric_options):
        names |= set(pm.get("metric", ref.plugin).cls.metric_names(opts))
    return names


@pytest.mark.parametrize("protocol", ["ch4_characterization", "ch1_closures_rbo_hand2", "ch5_exp1_workspace",
                                      "ch5_exp2_precision"])
def test_every_recorded_metric_is_declared(protocol, tmp_path):
    from softlab.engine.runner import start_run
    from softlab.store.read import read_store

    pm = get_plugin_manager()
    loaded = load_protocol(ROOT / "protocols" / f"{protocol}.yaml", pm=pm)
    declared = _declared(loaded, pm)
    schedule = expand(loaded.protocol, loaded.protocol.seed)
    schedule = replace(schedule, trials=schedule.trials[:1])  # one real trial is enough to see the names
    h = start_run(loaded, store=tmp_path / "s.sqlite", pm=pm, schedule=schedule)
    assert h.wait(300) == "done"
    with read_store(tmp_path / "s.sqlite") as r:
        cols = {c[2:] for c in r.trials(h.run_id).columns if c.startswith("m.")}
    assert cols, "the trial recorded no metric"
    assert cols <= declared, f"recorded but not declared: {sorted(cols - declared)}"


def _ch4_text(success: str) -> str:
    text = (ROOT / "protocols" / "ch4_characterization.yaml").read_text()
    return text + success


def test_a_threshold_on_an_unknown_metric_is_a_validation_error_with_a_hint(tmp_path):
    p = tmp_path / "t.yaml"
    p.write_text(_ch4_text("success: {plugin: threshold, options: {metric: placement_eror, value: 0.05}}\n"))
    (tmp_path / "devices").symlink_to(ROOT / "devices")
    with pytest.raises(ProtocolError) as exc:
        load_protocol(p, pm=get_plugin_manager())
    (prob,) = exc.value.problems
    assert prob.where.key_path == "success.options.metric" and prob.where.line is not None
    assert "placement_eror" in prob.message and "did you mean 'placement_error'" in prob.hint


def test_a_threshold_on_a_declared_metric_validates(tmp_path):
    p = tmp_path / "t.yaml"
    p.write_text(_ch4_text("success: {plugin: threshold, options: {metric: placement_error, value: 0.05}}\n"))
    (tmp_path / "devices").symlink_to(ROOT / "devices")
    loaded = load_protocol(p, pm=get_plugin_manager())
    assert loaded.criterion_options.metric == "placement_error"


def test_a_threshold_on_a_metric_plugin_output_validates(tmp_path):
    p = tmp_path / "t.yaml"
    text = _ch4_text("success: {plugin: threshold, options: {metric: trial_s, value: 60}}\n")
    text = text.replace("  - plugin: cooperative_transport_metrics\n",
                        "  - plugin: cooperative_transport_metrics\n  - {plugin: duration, options: {name: trial_s}}\n")
    p.write_text(text)
    (tmp_path / "devices").symlink_to(ROOT / "devices")
    load_protocol(p, pm=get_plugin_manager())


@pytest.mark.parametrize("normal", ["[0, 0, 0]", "[0.0, 1.0e-9, 0.0]"])
def test_a_zero_contact_normal_is_a_validation_error(tmp_path, normal):
    p = tmp_path / "t.yaml"
    p.write_text(_ch4_text("").replace("    timeout_s: 90 ", f"    normal: {normal}\n    timeout_s: 90 "))
    (tmp_path / "devices").symlink_to(ROOT / "devices")
    with pytest.raises(ProtocolError) as exc:
        load_protocol(p, pm=get_plugin_manager())
    (prob,) = exc.value.problems
    assert prob.where.key_path == "method.options.normal" and "no direction" in prob.message

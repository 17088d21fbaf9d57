"""The loader: locations of every key, rig resolution, plugin options, backend choice, hooks."""

import hashlib
from pathlib import Path

import pytest
from fakes_protocol import GOOD, FakeMethod, fake_plugin_manager

from softlab.errors import ProtocolError
from softlab.protocol.loader import load_protocol, load_rig, resolve_rig
from softlab.protocol.yamlsrc import parse


def problems_of(text, pm, path="p.yaml", **kw):
    with pytest.raises(ProtocolError) as exc:
        load_protocol(path, pm=pm, text=text, **kw)
    return exc.value.problems


def test_good_protocol_loads_with_everything_validated(pm):
    lp = load_protocol("study.yaml", pm=pm, text=GOOD)
    assert lp.sha256 == hashlib.sha256(GOOD.encode()).hexdigest()
    assert lp.text == GOOD
    assert lp.backend == "sim"
    assert isinstance(lp.method_options, FakeMethod.Options)
    assert (lp.method_options.f_min, lp.method_options.f_max) == (2.0, 8.0)
    assert lp.world_options.friction == 0.5
    assert set(lp.device_options) == {"arm", "ft"} and lp.device_options["ft"].rate_hz == 500
    assert lp.criterion_options.seconds == 6
    assert len(lp.metric_options) == 1
    assert isinstance(lp.participant_model, FakeMethod.ParticipantModel)
    assert lp.participant_model.skill == 0.3
    assert lp.rig_path is None and lp.protocol.rig.devices["arm"].plugin == "fake_arm"


def test_yaml_locations_of_keys_and_values():
    src, probs = parse("a: 1\nb:\n  c: [x, {d: 2}]\n  e: no\n", "f.yaml")
    assert not probs
    assert src.values[("a",)] == (1, 4)
    assert src.keys[("b", "c")] == (3, 3)
    assert src.values[("b", "c", 1, "d")] == (3, 14)
    assert src.data["b"]["e"] == "no"  # YAML 1.2: "no" stays a string
    loc = src.locate(("b", "c", 5, "zz"))
    assert (loc.line, loc.column) == (3, 6)  # falls back to the nearest existing parent


def test_yaml_12_scalars_and_merge_keys():
    src, probs = parse("a: [010, 0x1f, 1e3, -2.5e-3, true, on, ~, 1:30, 2024-01-01]\n"
                       "base: &b {x: 1, y: 2}\nder: {<<: *b, y: 3}\n")
    assert not probs
    assert src.data["a"][:5] == [10, 31, 1000.0, -2.5e-3, True]
    assert src.data["a"][5:] == ["on", None, "1:30", "2024-01-01"]
    assert src.data["der"] == {"x": 1, "y": 3}


def test_every_problem_is_collected_at_once(pm):
    bad = (GOOD.replace("f_min: 2", "f_min: 9").replace("count: 4,", "count: 4, cnt: 3,")
           .replace("fake_table", "fake_tabel").replace("rate_hz: 500}}\nworld", "rate_hz: -5}}\nworld"))
    probs = problems_of(bad, pm)
    keys = [p.where.key_path for p in probs]
    lines = [p.where.line for p in probs]
    assert lines == sorted(lines)  # reported in file order
    assert set(keys) >= {"rig.devices.ft.options.rate_hz", "participants.cnt", "world.plugin", "method.options"}
    cnt = next(p for p in probs if p.where.key_path == "participants.cnt")
    assert cnt.where.line == 13 and "did you mean 'count'" in cnt.hint


def test_design_checks_run_despite_unrelated_schema_errors(pm):
    bad = GOOD.replace("seed: 7", "seed: 7\nsafety: {max_force: -1}").replace("[method]\n", "[metod]\n")
    keys = {p.where.key_path for p in problems_of(bad, pm)}
    assert {"safety.max_force", "phases[0].cross[0]"} <= keys


def test_validate_protocol_hook_problems_get_line_numbers(pm):
    bad = GOOD.replace("name: test", "name: forbidden")
    (p,) = problems_of(bad, pm)
    assert p.where.key_path == "phases[1].name" and p.where.line == 22 and "forbidden" in p.message


def test_a_raising_hook_is_reported_not_raised():
    from softlab.hookspecs import hookimpl

    class Broken:
        @hookimpl
        def validate_protocol(self, protocol):
            raise RuntimeError("boom")

    pm = fake_plugin_manager()
    pm.add(Broken(), name="broken")
    (p,) = problems_of(GOOD, pm)
    assert "broken" in p.message and "boom" in p.message


def test_unknown_plugin_hint_names_plugins_that_failed_to_load(pm):
    pm.failed["closure_signature"] = "ImportError: no module named torch"
    (p,) = problems_of(GOOD.replace("plugin: fake_push", "plugin: closure_signature"), pm)
    assert p.where.key_path == "method.plugin"
    assert "failed to load" in p.hint and "closure_signature" in p.hint


def test_loader_works_with_no_plugins_at_all():
    from softlab.plugins import PluginManager

    probs = problems_of(GOOD, PluginManager(load_entry_points=False))
    assert {p.where.key_path for p in probs} >= {"method.plugin", "rig.devices.arm.plugin"}


def test_backend_precedence(pm):
    text = GOOD.replace("backend: sim", "backend: real").replace("{plugin: fake_ft, options: {rate_hz: 500}}",
                                                                 "{plugin: fake_ft, backend: sim}")
    assert load_protocol("p.yaml", pm=pm, text=text).backend == "real"  # the rig's
    with_p = text.replace("method: {plugin", "backend: sim\nmethod: {plugin")
    assert load_protocol("p.yaml", pm=pm, text=with_p).backend == "sim"  # protocol beats rig
    assert load_protocol("p.yaml", pm=pm, text=with_p, backend="real").backend == "real"  # CLI beats both
    with pytest.raises(ProtocolError):
        load_protocol("p.yaml", pm=pm, text=GOOD, backend="mars")


def test_device_without_the_backend_is_refused(pm):
    probs = problems_of(GOOD, pm, backend="real")
    assert any(p.where.key_path == "rig.devices.ft" and "no 'real' backend" in p.message for p in probs)


RIG = """\
format: 1
name: bench
devices:
  arm: {plugin: fake_arm}
  ft: {plugin: fake_ft}
"""


def _with_rig_ref(ref):
    start = GOOD.index("rig:\n")
    end = GOOD.index("world:")
    return GOOD[:start] + f"rig: {ref}\n" + GOOD[end:]


def test_rig_resolution_order(pm, tmp_path, monkeypatch):
    """Relative path first, then devices/rigs/<name>.yaml upwards from the protocol, then the cwd."""
    lab = tmp_path / "lab"
    (lab / "devices" / "rigs").mkdir(parents=True)
    (lab / "devices" / "rigs" / "bench.yaml").write_text(RIG)
    study = lab / "studies" / "s1"
    study.mkdir(parents=True)
    proto = study / "p.yaml"
    proto.write_text(_with_rig_ref("bench"))
    lp = load_protocol(proto, pm=pm)
    assert lp.rig_path == lab / "devices" / "rigs" / "bench.yaml"
    assert lp.rig.name == "bench" and lp.rig_text == RIG
    # a file next to the protocol wins over the search
    (study / "bench").write_text(RIG.replace("name: bench", "name: local"))
    assert load_protocol(proto, pm=pm).rig.name == "local"
    # the current directory is searched after the protocol's parents
    other = tmp_path / "elsewhere"
    (other / "devices" / "rigs").mkdir(parents=True)
    (other / "devices" / "rigs" / "cwd_rig.yaml").write_text(RIG.replace("name: bench", "name: cwd"))
    monkeypatch.chdir(other)
    assert resolve_rig("cwd_rig", study) == other / "devices" / "rigs" / "cwd_rig.yaml"
    rig, path = load_rig("cwd_rig", base=study, pm=pm)
    assert rig.name == "cwd"


def test_missing_rig_suggests_known_ones(pm, tmp_path):
    (tmp_path / "devices" / "rigs").mkdir(parents=True)
    (tmp_path / "devices" / "rigs" / "bench.yaml").write_text(RIG)
    proto = tmp_path / "p.yaml"
    proto.write_text(_with_rig_ref("bnch"))
    (p,) = _problems_file(proto, pm)
    assert p.where.key_path == "rig" and p.where.line == 3 and "did you mean 'bench'" in p.hint


def _problems_file(path, pm):
    with pytest.raises(ProtocolError) as exc:
        load_protocol(path, pm=pm)
    return exc.value.problems


def test_rig_file_errors_point_into_the_rig_file(pm, tmp_path):
    (tmp_path / "rig.yaml").write_text(RIG.replace("fake_ft}", "fake_ft, options: {rate_hz: 0}}"))
    proto = tmp_path / "p.yaml"
    proto.write_text(_with_rig_ref("rig.yaml"))
    (p,) = _problems_file(proto, pm)
    assert p.where.file == str(tmp_path / "rig.yaml")
    assert (p.where.line, p.where.key_path) == (5, "devices.ft.options.rate_hz")


def test_method_roles_must_be_in_the_rig(pm):
    text = GOOD.replace("    ft: {plugin: fake_ft, options: {rate_hz: 500}}\n", "")
    (p,) = problems_of(text, pm)
    assert p.where.key_path == "rig" and "'ft'" in p.message


def test_bundled_protocols_and_rigs_validate_when_their_plugins_load():
    """Every protocol in protocols/ passes schema and design checks; plugin checks when installed."""
    from softlab.plugins import PluginManager
    from softlab.protocol.loader import check_text

    root = Path(__file__).resolve().parents[2]
    pm = PluginManager()
    for path in sorted((root / "protocols").rglob("*.yaml")):
        _, probs = check_text(path.read_text(encoding="utf-8"), path=path, pm=pm)
        plugin_level = ("unknown method", "unknown world", "unknown device", "unknown criterion",
                        "unknown metric", "plugins could not be loaded")
        real = [p for p in probs if not (pm.failed and any(s in p.message for s in plugin_level))]
        assert not real, "\n".join(str(p) for p in real)


def test_bundled_rig_files_validate():
    from softlab.plugins import PluginManager
    from softlab.protocol.loader import check_rig_text

    root = Path(__file__).resolve().parents[2]
    pm = PluginManager()
    for path in sorted((root / "devices" / "rigs").glob("*.yaml")):
        _, probs = check_rig_text(path.read_text(encoding="utf-8"), path=path, pm=pm)
        real = [p for p in probs if not (pm.failed and "unknown device" in p.message)]
        assert not real, "\n".join(str(p) for p in real)


def test_operator_criterion_needs_no_plugin(pm):
    lp = load_protocol("p.yaml", pm=pm, text=GOOD.replace("success: {plugin: held, options: {seconds: 6}}",
                                                          "success: {plugin: operator}"))
    assert lp.criterion_options is None and lp.protocol.success.plugin == "operator"


def test_odd_hook_results_are_reported_not_raised():
    from softlab.errors import Location, Problem
    from softlab.hookspecs import hookimpl

    class Single:
        @hookimpl
        def validate_protocol(self, protocol):
            return Problem("one problem", Location(path=("method", "plugin")))

    class Weird:
        @hookimpl
        def validate_protocol(self, protocol):
            return 42

    pm = fake_plugin_manager()
    pm.add(Single(), name="single")
    pm.add(Weird(), name="weird")
    probs = problems_of(GOOD, pm)
    assert any(p.message == "one problem" and p.where.line == 9 for p in probs)
    assert any("weird" in p.message for p in probs)


def test_a_method_without_options_model_takes_no_options():
    from softlab.hookspecs import hookimpl

    class Bare:
        name = "bare"
        roles = {}

    class Plugin:
        @hookimpl
        def register_methods(self, register):
            register(Bare)

    pm = fake_plugin_manager()
    pm.add(Plugin(), name="bare")
    text = GOOD.replace("method: {plugin: fake_push, options: {f_min: 2, f_max: 8}}", "method: {plugin: bare}")
    assert load_protocol("p.yaml", pm=pm, text=text).method_options.model_dump() == {}
    (p,) = problems_of(text.replace("{plugin: bare}", "{plugin: bare, options: {x: 1}}"), pm)
    assert p.where.key_path == "method.options" and "takes no options" in p.message

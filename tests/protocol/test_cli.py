"""`softlab plan`, `softlab schema` and `softlab validate` output."""

import json

from fakes_protocol import GOOD

from softlab.protocol.schema import Protocol


def write(tmp_path, text=GOOD, name="study.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_validate_ok_lines(run_cli, tmp_path):
    code, out, err = run_cli("validate", write(tmp_path), write(tmp_path, name="again.yaml"))
    assert code == 0, err
    assert out.splitlines() == [f"ok: {tmp_path / 'study.yaml'} (32 trials)", f"ok: {tmp_path / 'again.yaml'} (32 trials)"]


def test_validate_json_mixes_good_and_bad(run_cli, tmp_path):
    code, out, _ = run_cli("validate", "--json", write(tmp_path), write(tmp_path, "format: 1\n", "bad.yaml"))
    assert code == 2
    doc = json.loads(out)
    assert [f["ok"] for f in doc["files"]] == [True, False]
    assert doc["files"][0]["trials"] == 32
    assert {p["key"] for p in doc["files"][1]["problems"]} >= {"name", "rig", "method", "phases"}


def test_plan_json_is_stable_and_seeded(run_cli, tmp_path):
    path = write(tmp_path)
    code, a, _ = run_cli("plan", "--json", path)
    assert code == 0
    _, b, _ = run_cli("plan", "--json", path)
    _, c, _ = run_cli("plan", "--json", "--seed", "8", path)
    assert a == b
    da, dc = json.loads(a), json.loads(c)
    assert da["seed"] == 7 and dc["seed"] == 8
    assert [t["seed"] for t in da["trials"]] != [t["seed"] for t in dc["trials"]]
    assert len(da["trials"]) == da["counts"]["trials"] == 32
    t0 = da["trials"][0]
    assert set(t0) == {"index", "phase", "participant", "levels", "codes", "seed", "repetition", "optional",
                       "participant_index"}
    assert da["codes"]["method"]["EP"] == t0["codes"]["method"]


def test_plan_text_fits_100_columns(run_cli, tmp_path):
    long = GOOD.replace("box: {levels: [small, large]}",
                        "box: {levels: [a_very_long_level_name_indeed_number_one, another_very_long_level_name]}")
    long = long.replace("levels: {box: [large]}", "levels: {box: [another_very_long_level_name]}")
    code, out, _ = run_cli("plan", write(tmp_path, long))
    assert code == 0
    assert max(len(line) for line in out.splitlines()) <= 100
    assert "counts: 32 trials" in out
    assert "P04" in out and "training" in out


def test_plan_of_a_bad_protocol_exits_2(run_cli, tmp_path):
    code, out, err = run_cli("plan", write(tmp_path, GOOD.replace("[method]", "[metod]")))
    assert code == 2 and "phases[0].cross[0]" in err and "did you mean 'method'" in err


def test_schema_is_the_protocol_model(run_cli):
    code, out, _ = run_cli("schema")
    assert code == 0
    doc = json.loads(out)
    assert doc["$id"] == "urn:softlab:protocol:v1" and doc["x-softlab-format"] == 1
    assert doc["properties"] == Protocol.model_json_schema()["properties"]
    assert doc["additionalProperties"] is False
    code, out, _ = run_cli("schema", "--rig")
    assert "devices" in json.loads(out)["properties"]


def test_plan_for_one_participant(run_cli, tmp_path):
    path = write(tmp_path)
    code, out, _ = run_cli("plan", "--participant", "P03", path)
    assert code == 0
    rows = [line for line in out.splitlines() if line[:4].strip().isdigit()]
    assert len(rows) == 8 and all(" P03 " in r for r in rows)
    code, _, err = run_cli("plan", "--participant", "P3", path)
    assert code == 2 and "no participant 'P3'" in err


def _yaml_data(text):
    from softlab.protocol.yamlsrc import parse

    src, problems = parse(text)
    assert not problems
    return src.data


def test_json_schema_accepts_good_and_rejects_bad_protocols(run_cli):
    """The printed schema, checked by an independent validator (jsonschema), agrees with softlab."""
    jsonschema = __import__("pytest").importorskip("jsonschema")
    code, out, _ = run_cli("schema")
    plain = json.loads(out)
    code, out, _ = run_cli("schema", "--with-plugins")
    narrowed = json.loads(out)
    good = _yaml_data(GOOD)
    for schema in (plain, narrowed):
        jsonschema.Draft202012Validator.check_schema(schema)
        jsonschema.validate(good, schema)
    v_plain = jsonschema.Draft202012Validator(plain)
    v_narrow = jsonschema.Draft202012Validator(narrowed)
    typo = _yaml_data(GOOD.replace("phases:", "phasez:"))
    assert not v_plain.is_valid(typo) and not v_narrow.is_valid(typo)
    # only the plugin-aware schema knows the method's options and the installed names
    bad_option = _yaml_data(GOOD.replace("f_min: 2", "f_mn: 2"))
    assert v_plain.is_valid(bad_option) and not v_narrow.is_valid(bad_option)
    unknown = _yaml_data(GOOD.replace("plugin: fake_arm", "plugin: fake_arn"))
    assert v_plain.is_valid(unknown) and not v_narrow.is_valid(unknown)
    names = [v["properties"]["plugin"]["const"] for v in narrowed["properties"]["method"]["anyOf"]]
    assert names == ["fake_push"]

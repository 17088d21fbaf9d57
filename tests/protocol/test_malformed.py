"""The malformed-protocol corpus: every file gives exit 2 and a located problem, never a traceback.

Each corpus file's first line says what is expected (``# expect: KEY | MESSAGE``:
the key path of a problem and a piece of its message; ``-`` for no key path).
Files that cannot carry a comment (empty, binary, not UTF-8) are listed here.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

CORPUS = Path(__file__).resolve().parents[1] / "fixtures" / "malformed"
FILES = sorted(CORPUS.glob("*.yaml"))
NO_HEADER = {
    "empty.yaml": ("-", "empty"),
    "binary_garbage.yaml": ("-", "not UTF-8"),
    "latin1.yaml": ("-", "not UTF-8"),
}


def expectation(path: Path) -> tuple[str, str]:
    if path.name in NO_HEADER:
        return NO_HEADER[path.name]
    first = path.read_text(encoding="utf-8").split("\n", 1)[0]
    assert first.startswith("# expect: "), f"{path.name} lacks its '# expect:' line"
    key, msg = first[len("# expect: "):].split(" | ", 1)
    return key.strip(), msg.strip()


def test_the_corpus_is_large_enough():
    assert len(FILES) >= 30


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_malformed_file_exits_2_with_a_location(path, run_cli):
    code, out, err = run_cli("validate", "--json", path)
    assert code == 2, out + err
    assert "Traceback" not in err
    doc = json.loads(out)
    assert doc["ok"] is False
    problems = doc["files"][0]["problems"]
    assert problems, "no problem reported"
    key, msg = expectation(path)
    hits = [p for p in problems if msg in p["message"] + " " + (p["hint"] or "")]
    if key != "-":
        hits = [p for p in hits if p["key"] == key]
    assert hits, f"expected key {key!r} with {msg!r}; got {json.dumps(problems, indent=1)}"
    for p in hits:
        assert p["line"] is not None and p["column"] is not None, p
        assert p["file"], p
        assert "internal error" not in p["message"]


def test_human_output_names_file_line_and_key(run_cli):
    path = CORPUS / "bad_order.yaml"
    code, out, err = run_cli("validate", path)
    assert code == 2
    # the order key is on the last line of the file
    n_lines = len(path.read_text().splitlines())
    assert f"{path}:{n_lines}:12 (phases[0].order)" in err
    assert "did you mean 'random'?" in err


def test_rig_file_problems_point_at_the_rig_file(run_cli):
    code, out, _ = run_cli("validate", "--json", CORPUS / "rig_file_bad.yaml")
    problems = json.loads(out)["files"][0]["problems"]
    p = next(p for p in problems if p["key"] == "devices.arm.plugn")
    assert p["file"].endswith("bad_rig.yaml")
    assert p["line"] == 5  # "  arm: {plugn: fake_arm}" in the rig file


def test_validate_collects_every_file(run_cli, tmp_path):
    code, out, err = run_cli("validate", CORPUS / "bad_order.yaml", CORPUS / "empty.yaml", tmp_path,
                             tmp_path / "missing.yaml")
    assert code == 2
    for name in ("bad_order.yaml", "empty.yaml", str(tmp_path), "missing.yaml"):
        assert name in err


def test_generated_hostile_inputs(run_cli, tmp_path):
    """A 1 MB line, deep block nesting and a huge flow nesting: located problems, no traceback."""
    long_line = tmp_path / "long_line.yaml"
    long_line.write_text("format: 1\nname: " + "x" * (1024 * 1024) + "\n")
    deep_block = tmp_path / "deep_block.yaml"
    deep_block.write_text("format: 1\n" + "".join("  " * i + f"k{i}:\n" for i in range(200)) + "  " * 200 + "v\n")
    deep_flow = tmp_path / "deep_flow.yaml"
    deep_flow.write_text("format: 1\nx: " + "[" * 50000 + "]" * 50000 + "\n")
    for path in (long_line, deep_block, deep_flow):
        code, out, err = run_cli("validate", "--json", path)
        assert code == 2
        problems = json.loads(out)["files"][0]["problems"]
        assert all(p["line"] is not None for p in problems), problems


def test_corpus_through_a_real_subprocess():
    """The whole corpus through `python -m softlab validate --json`, no plugins loaded: every file
    fails with a located problem, exit 2, no traceback."""
    env = dict(os.environ, SOFTLAB_PLUGINS="")
    proc = subprocess.run([sys.executable, "-m", "softlab", "validate", "--json", *map(str, FILES)],
                          capture_output=True, text=True, env=env, timeout=240)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    doc = json.loads(proc.stdout)
    assert [f["file"] for f in doc["files"]] == [str(f) for f in FILES]
    for f in doc["files"]:
        assert not f["ok"] and f["problems"], f["file"]
        assert any(p["line"] is not None for p in f["problems"]), f
    human = subprocess.run([sys.executable, "-m", "softlab", "validate", str(CORPUS / "unknown_method.yaml")],
                           capture_output=True, text=True, env=env, timeout=120)
    assert human.returncode == 2 and "unknown method 'fake_psh'" in human.stderr

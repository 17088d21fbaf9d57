"""Protocol files an attacker or an unlucky lab could hand over: self-merging anchors, pipes, devices."""

import os
import sys
import threading

import pytest

from softlab.protocol.yamlsrc import parse

SELF_MERGE = "format: 1\nname: t\nmethod: &m {<<: *m}\n"


@pytest.mark.parametrize("text", [SELF_MERGE, "a: &a {x: 1, b: {<<: *a}}\n", "a: &a {x: 1, b: &b {<<: [*a]}}\n"])
def test_a_mapping_that_merges_itself_is_a_located_problem_not_a_recursion(text):
    src, probs = parse(text, "m.yaml")
    msgs = [p.message for p in probs]
    assert any("merges a mapping into itself" in m for m in msgs), msgs
    assert all(p.where.line is not None for p in probs)


def test_merging_an_earlier_anchor_still_works():
    src, probs = parse("base: &b {x: 1}\nder: {<<: *b, y: 2}\nagain: {<<: [*b], z: 3}\n")
    assert not probs
    assert src.data["der"] == {"x": 1, "y": 2} and src.data["again"] == {"x": 1, "z": 3}


@pytest.mark.parametrize("command", ["validate", "plan", "run"])
def test_self_merge_exits_2_from_every_command(run_cli, tmp_path, command):
    p = tmp_path / "m.yaml"
    p.write_text(SELF_MERGE)
    args = [command, p] + (["--headless", "--store", tmp_path / "s.sqlite"] if command == "run" else [])
    code, out, err = run_cli(*args)
    assert code == 2
    assert "Traceback" not in err and "internal error" not in err + out
    assert "merges a mapping into itself" in err + out


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no named pipes on this platform")
@pytest.mark.parametrize("command", ["validate", "plan", "run"])
def test_a_fifo_is_refused_without_blocking(run_cli, tmp_path, command):
    fifo = tmp_path / "p.yaml"
    os.mkfifo(fifo)
    result = {}

    def go():
        args = [command, fifo] + (["--headless", "--store", tmp_path / "s.sqlite"] if command == "run" else [])
        result["r"] = run_cli(*args)

    t = threading.Thread(target=go, daemon=True)
    t.start()
    t.join(20)
    if t.is_alive():  # unblock the reader so the test process can end, then fail
        with open(fifo, "w"):
            pass
        t.join(5)
        pytest.fail(f"softlab {command} blocked on a FIFO")
    code, out, err = result["r"]
    assert code == 2 and "not a regular file" in err + out


@pytest.mark.skipif(sys.platform == "win32" or not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_a_device_file_is_refused(run_cli):
    code, out, err = run_cli("validate", "/dev/zero")
    assert code == 2 and "not a regular file" in err + out

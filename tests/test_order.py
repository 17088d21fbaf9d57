"""The suite runs in a random order on every run, prints the order's seed, and the seed repeats the order."""

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET = "tests/ch1/test_alignment.py"  # a quick file with enough tests for orders to differ


def collected(*args):
    res = subprocess.run(
        [sys.executable, "-m", "pytest", TARGET, "--collect-only", *args],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    ids = [line for line in res.stdout.splitlines() if line.startswith(TARGET + "::")]
    assert len(ids) >= 8
    return ids, res.stdout


def test_dev_extras_shuffle_the_tests():
    dev = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["optional-dependencies"]["dev"]
    assert any(req.startswith("pytest-randomly") for req in dev)


def test_the_seed_is_printed_and_repeats_the_order():
    a, out = collected("--randomly-seed=5")
    assert "test order: random, seed 5; rerun with --randomly-seed=5" in out
    assert collected("--randomly-seed=5")[0] == a
    other = collected("--randomly-seed=6")[0]
    assert other != a and sorted(other) == sorted(a)  # fixed seeds: a fixed pair of orders
    in_file_order, out = collected("-p", "no:randomly")
    assert "test order: random" not in out and sorted(in_file_order) == sorted(a)

"""Every `sh` example in README.md runs, as a user would type it (long protocols with fewer trials)."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


def sh_blocks():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return re.findall(r"```sh\n(.*?)```", text, flags=re.S)


def reduce_protocol(path: Path) -> None:
    """Fewer trials, same design: one repetition per cell and at most 4 participants."""
    doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    if not isinstance(doc, dict) or "phases" not in doc:
        return
    for phase in doc["phases"]:
        phase["repetitions"] = 1
        gate = phase.get("gate")
        if gate:
            gate["max_trials"] = min(gate["max_trials"], 2 * max(gate.get("min_trials") or 1, 1))
            if gate.get("min_trials"):
                gate["min_trials"] = min(gate["min_trials"], gate["max_trials"])
    part = doc.get("participants") or {}
    latin = (doc.get("counterbalance") or {}).get("scheme") == "latin_square"
    if part.get("count") and part["count"] > 4 and not latin:
        part["count"] = 4
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")


@pytest.fixture
def workdir(tmp_path):
    shutil.copytree(ROOT / "protocols", tmp_path / "protocols")
    shutil.copytree(ROOT / "devices", tmp_path / "devices")
    for p in (tmp_path / "protocols").glob("*.yaml"):
        reduce_protocol(p)
    return tmp_path


def test_readme_has_the_two_setup_commands_first():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    first = re.search(r"```bash\n(.*?)```", text, flags=re.S).group(1).strip().splitlines()
    assert first[0].startswith("bash scripts/setup.sh && .venv/bin/softlab run protocols/")
    assert first[1] == "bash scripts/setup.sh && .venv/bin/python -m pytest"
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert first[1] in ci


@pytest.mark.slow
@pytest.mark.parametrize("block", sh_blocks(), ids=lambda b: b.strip().splitlines()[0][:40])
def test_readme_example_runs(block, workdir):
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env.pop("SOFTLAB_STORE", None)
    script = "set -euo pipefail\n" + block
    res = subprocess.run(["bash", "-c", script], cwd=workdir, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, f"README example failed:\n{block}\nstdout:\n{res.stdout[-3000:]}\nstderr:\n{res.stderr[-3000:]}"
    assert "Traceback" not in res.stderr

"""`.gitignore` covers what the README's commands and the test suite write in the checkout."""

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def readme_outputs() -> set[str]:
    """Files and folders the README's shell examples (blocks and inline) write: --store FILE, --out DIR, > FILE."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = "\n".join(re.findall(r"```(?:sh|bash)\n(.*?)```", text, flags=re.S))
    blocks += "\n" + "\n".join(re.findall(r"`(softlab [^`]*)`", text))  # inline commands
    out = set(re.findall(r"--store\s+(\S+)", blocks))
    out |= {d.rstrip("/") + "/trials.csv" for d in re.findall(r"--out\s+(\S+)", blocks)}
    out |= set(re.findall(r">\s*([\w.\-/]+)", blocks))
    return {p.strip("'\")") for p in out}


def ignored(paths: list[str]) -> set[str]:
    res = subprocess.run(["git", "check-ignore", "--no-index", *paths], cwd=ROOT, capture_output=True, text=True)
    return set(res.stdout.split())


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(), reason="not a git checkout")
def test_readme_session_and_test_outputs_are_ignored():
    written = readme_outputs()
    assert {"demo.sqlite", "export/trials.csv", "protocol.schema.json"} <= written
    stores = [f"{p}{suffix}" for p in written if p.endswith(".sqlite") for suffix in ("", "-wal", "-shm", "-journal")]
    paths = sorted(written | set(stores) | {"softlab-store.sqlite", "softlab-store.sqlite-wal", ".hypothesis/examples/x",
                                            ".pytest_cache/v/x", "snapshot_report.html"})
    assert ignored(paths) == set(paths)


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(), reason="not a git checkout")
def test_sources_are_not_ignored():
    keep = ["softlab/cli/app.py", "protocols/ch4_characterization.yaml", "tests/tui/__snapshots__/x.svg",
            "devices/hands/rbo_hand2.xml", "docs/architecture.md"]
    assert ignored(keep) == set()

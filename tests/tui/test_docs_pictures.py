"""docs/tui.md shows the snapshot tests' own SVG files: each picture it names exists and is the snapshot of a
test in test_snapshots.py (so re-recording the snapshots redraws the pictures), and the four views the docs
promise (operator, participant, a modal, a finished run) are among them."""

import ast
import re
from pathlib import Path

HERE = Path(__file__).resolve().parent
DOC = HERE.parents[1] / "docs" / "tui.md"
SNAPSHOTS = HERE / "__snapshots__" / "test_snapshots"


def pictures() -> list[Path]:
    return [(DOC.parent / link).resolve() for link in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", DOC.read_text("utf-8"))]


def snapshot_tests() -> set[str]:
    tree = ast.parse((HERE / "test_snapshots.py").read_text("utf-8"))
    return {n.name for n in tree.body if isinstance(n, ast.FunctionDef) and n.name.startswith("test_")}


def test_every_picture_is_an_existing_snapshot_of_a_snapshot_test():
    shown = pictures()
    assert shown, "docs/tui.md shows no picture"
    tests = snapshot_tests()
    for path in shown:
        assert path.is_file(), f"docs/tui.md names {path.name}, which does not exist"
        assert path.parent == SNAPSHOTS.resolve(), f"{path.name} is not one of the snapshot tests' files"
        assert path.stem in tests, f"{path.name}: no test {path.stem} in test_snapshots.py records it"
        assert path.read_text("utf-8").lstrip().startswith("<svg")


def test_the_promised_views_are_shown():
    names = {p.stem for p in pictures()}
    assert {"test_operator_view", "test_participant_view", "test_verdict_modal",
            "test_monitor_of_a_finished_run_from_the_store"} <= names
    # and every snapshot file on disk belongs to a test (no stale picture lingers beside them)
    assert {p.stem for p in SNAPSHOTS.glob("*.svg")} <= snapshot_tests()

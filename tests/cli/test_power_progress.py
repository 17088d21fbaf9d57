"""`softlab power`'s study count: carriage returns on a terminal only, plain lines in a log or pipe."""

import io
from pathlib import Path

import pytest

from softlab.cli.app import main
from softlab.cli.power import StudyProgress

ROOT = Path(__file__).resolve().parents[2]


class FakeTerminal(io.StringIO):
    def isatty(self):
        return True


def test_not_a_terminal_writes_plain_lines_without_carriage_returns():
    out = io.StringIO()
    p = StudyProgress(25, out)
    for _ in range(25):
        p()
    p.close()
    text = out.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert lines[-1] == "simulated 25/25 studies"
    assert 2 <= len(lines) <= 13  # a line per tenth of the way, not one per study
    assert lines.count("simulated 25/25 studies") == 1


def test_terminal_rewrites_one_line_in_place():
    out = FakeTerminal()
    p = StudyProgress(3, out)
    for _ in range(3):
        p()
    p.close()
    assert out.getvalue() == "\rsimulated 1/3 studies\rsimulated 2/3 studies\rsimulated 3/3 studies\n"


def test_json_output_writes_no_progress():
    out = io.StringIO()
    p = StudyProgress(3, out, quiet=True)
    p()
    p.close()
    assert out.getvalue() == ""


def test_power_command_progress_in_a_pipe_has_no_carriage_return(capsys):
    with pytest.raises(SystemExit) as e:
        main(["power", str(ROOT / "protocols" / "ch5_exp1_workspace.yaml"), "--metric", "height",
              "--within", "posture", "--participants", "6:6", "--seeds", "2",
              "--effect", "participants.model.postures.fingerpen.size_y=0.7", "--executor", "inprocess"])
    out = capsys.readouterr()
    assert e.value.code == 0, out.err
    assert "\r" not in out.err
    assert "simulated 2/2 studies\n" in out.err
    assert "power of height" in out.out

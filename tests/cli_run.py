"""Run `softlab ARGS...` in-process for a test: (exit code, stdout, stderr), and never a traceback."""

import pytest

from softlab.cli.app import main


def cli(capsys, *args):
    with pytest.raises(SystemExit) as e:
        main([str(a) for a in args])
    out = capsys.readouterr()
    assert "Traceback" not in out.out + out.err, out.err
    return e.value.code, out.out, out.err

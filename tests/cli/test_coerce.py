"""softlab.cli.coerce: plain CLI values converted without pydantic give what typer's own coercion gives.

For each kind of parameter the fast path takes (str, bool, int, float, an
Enum, a Path, a list of one of them) and for values both plain and not, the
converted value (or the error message) must equal typer's: a value that is
not plainly of its type goes to typer's own path, so its error is typer's.
"""

import enum
import subprocess
import sys
from pathlib import Path

import pytest
import typer
from typer import _coercion, core
from typer.models import OptionInfo

from softlab.cli import coerce

pytestmark = pytest.mark.skipif(not coerce.install(), reason="this typer has no runtime-parameter internals")


class Color(str, enum.Enum):
    red = "red"
    green = "green"


VALUES = {
    str: ["x", "", " a b ", "é"],
    bool: [True, False],
    int: ["0", "-3", "+7", "12345678901234567890", "1.5", "abc", " 4", "1_000", "", "٣"],
    float: ["0", "-3.25", "1e-3", ".5", "5.", "nan", "inf", "abc", "1,5", " 2", "1_0.5", ""],
    Color: ["red", "green", "blue", "RED"],
    Path: ["a/b", ".", "/tmp/does-not-matter", ""],
    list[int]: [["1", "2"], ["1", "x"], ("3",)],
    list[Path]: [["a", "b/c"]],
}


def _typer_result(rp, value):
    try:
        out = rp._coerce_value(value, None, None)
        return ("ok", type(out).__name__, repr(out))  # repr: nan equals nan
    except Exception as exc:  # BadParameter / ValueError: compare the words
        return ("error", type(exc).__name__, str(exc))


@pytest.mark.parametrize("annotation", list(VALUES), ids=lambda a: getattr(a, "__name__", str(a)))
def test_plain_conversion_equals_typers(annotation):
    original = core.build_runtime_param
    assert getattr(original, "softlab_plain", False), "installed at import of softlab.cli.app"
    desc = _coercion.resolve_type_descriptor(annotation, OptionInfo())
    assert coerce._kind(desc) is not None, f"{annotation} should take the plain path"
    plain = original(desc)
    assert type(plain).__name__ == "PlainRuntimeParam"
    typers = _coercion.build_runtime_param(desc)  # typer's own, untouched in its module
    assert type(typers).__name__ != "PlainRuntimeParam"
    for value in VALUES[annotation]:
        got, want = _typer_result(plain, value), _typer_result(typers, value)
        assert got == want, (annotation, value)


def test_constrained_and_unusual_parameters_keep_typers_path():
    for annotation, info in ((int, OptionInfo(min=0)), (float, OptionInfo(max=1.0, clamp=True)),
                             (str, OptionInfo(parser=str.upper)), (tuple[int, int], OptionInfo())):
        desc = _coercion.resolve_type_descriptor(annotation, info)
        assert coerce._kind(desc) is None, annotation


def test_a_bad_number_on_the_command_line_is_typers_error(tmp_path):
    """Through a real command: the plain path converts, a malformed value gets typer's own message."""
    app = typer.Typer()

    @app.command()
    def cmd(n: int = typer.Option(1, "--n"), x: float = typer.Option(0.0, "--x"), p: Path = typer.Option(".")):
        typer.echo(f"{n!r} {x!r} {p!r}")

    from typer.testing import CliRunner

    runner = CliRunner()
    ok = runner.invoke(app, ["--n", "5", "--x", "2.5", "--p", "a/b"])
    assert ok.exit_code == 0, ok.output
    assert ok.output.strip() == f"5 2.5 {Path('a/b')!r}"
    bad = runner.invoke(app, ["--n", "five"])
    assert bad.exit_code == 2
    assert "Invalid value for '--n'" in bad.output and "valid integer" in bad.output


def test_softlab_commands_import_no_typer_adapters():
    """`softlab --version` and a plugin command with plain options never import typer's pydantic adapters."""
    code = ("import sys\nfrom softlab.cli.app import main\n"
            "try:\n    main(['contact', 'pressure', '--wrench', '0,0,10,0,0,0'])\nexcept SystemExit:\n    pass\n"
            "print('typer._adapters' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().splitlines()[-1] == "False"

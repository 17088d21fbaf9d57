"""One help style for every command, core and plugin: plain text like `softlab --help`, no boxes, flags
without `<bool>`, positional arguments as RUN / FILES..., never typer's `{run}`."""

import pytest
import typer

from softlab.cli.app import app, main


def _paths():
    """Every command path under `softlab`, plugin command groups and their subcommands included."""
    root = typer.main.get_command(app)
    ctx = typer.Context(root, info_name="softlab")
    out = []

    def walk(group, ctx, prefix):
        for name in group.list_commands(ctx):
            cmd = group.get_command(ctx, name)
            if cmd is None:
                continue
            out.append(prefix + [name])
            if hasattr(cmd, "list_commands"):
                walk(cmd, typer.Context(cmd, info_name=name, parent=ctx), prefix + [name])

    walk(root, ctx, [])
    return out


PATHS = _paths()


def test_every_core_and_plugin_group_is_checked():
    names = {" ".join(p) for p in PATHS}
    assert {"run", "show", "monitor", "compare", "power", "plugins new", "cs", "contact", "hand",
            "hand manipulability", "cs compute", "contact pressure"} <= names


@pytest.mark.parametrize("path", [[]] + PATHS, ids=lambda p: " ".join(p) or "softlab")
def test_help_has_one_style(path, capsys):
    with pytest.raises(SystemExit) as e:
        main([*path, "--help"])
    text = capsys.readouterr().out
    assert e.value.code == 0
    assert text.startswith("Usage: softlab " + " ".join(path)), text[:200]
    assert "<bool>" not in text
    assert "{" not in text.split("\n", 1)[0]  # the usage line: RUN, not {run}
    assert "╭" not in text and "│" not in text  # no rich boxes
    assert "\nOptions:\n" in text
    assert "  --help" in text and "Show this message and exit." in text
    for line in text.splitlines():
        if line.strip().startswith("--help"):
            assert line.split() == ["--help", "Show", "this", "message", "and", "exit."]


def test_missing_argument_is_named_as_in_the_usage_line(capsys):
    with pytest.raises(SystemExit) as e:
        main(["validate"])
    err = capsys.readouterr().err
    assert e.value.code == 2
    assert "Usage: softlab validate [OPTIONS] FILES..." in err
    assert "Missing argument 'FILES'" in err and "Traceback" not in err

"""The `softlab` command: a lazy command group.

Core commands live one module per command (group) under ``softlab.cli``;
plugin command groups are declared in the entry-point group
``softlab.commands``. Neither is imported until invoked, so ``softlab --help``
starts fast and imports no plugin (their help line is read from the module's
docstring with ``ast``, without executing it).

Every SoftlabError becomes a message on stderr and its exit code (2 for bad
input, 1 for a failed or stopped run); no traceback reaches a user for bad input.
"""

from __future__ import annotations

import gc
import sys

import typer
from typer import _click as click  # typer vendors click; use the same classes
from typer.core import TyperArgument, TyperGroup

from softlab.cli import coerce

coerce.install()  # plain str/int/float/path values without typer's pydantic adapters (softlab/cli/coerce.py)

# name -> (module, one-line help). The module exposes `app` (a typer.Typer).
CORE_COMMANDS: dict[str, tuple[str, str]] = {
    "validate": ("softlab.cli.validate", "Check protocol files; every problem with file, line and key."),
    "plan": ("softlab.cli.plan", "Print the expanded trial schedule of a protocol, touching no device."),
    "schema": ("softlab.cli.schema", "Print the protocol format as JSON Schema (for editors)."),
    "plugins": ("softlab.cli.plugins", "List installed plugins, or scaffold a new plugin package."),
    "run": ("softlab.cli.run", "Run a protocol on the simulated or real rig, recording every trial."),
    "resume": ("softlab.cli.run", "Resume an interrupted run with the same order and seeds."),
    "runs": ("softlab.cli.results", "List the runs in the store."),
    "show": ("softlab.cli.results", "Summarise a run: status counts, success table, metrics."),
    "export": ("softlab.cli.results", "Export a run's trials, events and streams as CSV or Parquet."),
    "monitor": ("softlab.cli.monitor", "Watch a run live (or read a finished one) in the terminal UI."),
    "control": ("softlab.cli.control", "Control a running run from another terminal: pause, resume, stop, e-stop."),
    "report": ("softlab.cli.report", "Write a report of runs (HTML or Markdown): provenance, tables, figures."),
    "reproduce": ("softlab.cli.reproduce", "Re-run the thesis in simulation: one report, the thesis's numbers beside softlab's."),
    "compare": ("softlab.cli.compare", "Compare a metric between conditions with the right statistical test."),
    "power": ("softlab.cli.power", "Estimate statistical power by simulating virtual participants."),
    "doctor": ("softlab.cli.doctor", "Check Python, packages, MuJoCo, serial ports, a rig's hosts, disk; say what to fix."),
}


def _module_source(module: str):
    """Path of a module's source, found without importing it or its parent packages."""
    import importlib.util
    from pathlib import Path

    top, *rest = module.split(".")
    spec = importlib.util.find_spec(top)  # a top-level lookup imports nothing
    if spec is None:
        return None
    bases = [Path(p) for p in (spec.submodule_search_locations or [])]
    if not rest:
        return Path(spec.origin) if spec.origin else None
    for base in bases:
        candidate = base.joinpath(*rest)
        for path in (candidate.with_suffix(".py"), candidate / "__init__.py"):
            if path.is_file():
                return path
    return None


def _module_help(module: str) -> str:
    """First docstring line of a module, read with ast: no plugin code runs for `--help`."""
    import ast

    try:
        path = _module_source(module)
        if path is None:
            return ""
        doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
        return doc.strip().split("\n")[0]
    except Exception:
        return ""


class _Argument(TyperArgument):
    """A positional argument as help names it: ``RUN``, ``[RUN]``, ``FILES...`` (typer's own is ``{run}``)."""

    def _name(self) -> str:
        return self.metavar or (self.name or "").upper()

    def _rich_display_name(self) -> str:
        return self._name() + ("..." if self.nargs != 1 else "")

    def get_error_hint(self) -> str:
        return f"'{self._name()}'"

    def _usage_display_name(self) -> str:
        name = self._name() if self.required else f"[{self._name()}]"
        return name + ("..." if self.nargs != 1 else "")


def uniform_help(command) -> None:
    """One help style for every command, core or plugin: plain text (no boxes), like ``softlab --help``,
    flags without a ``<bool>``, positional arguments as ``RUN`` / ``FILES...``. Applied to the whole tree
    of a command group as it is loaded, so a plugin's group needs no settings of its own."""
    if hasattr(command, "rich_markup_mode"):
        command.rich_markup_mode = None
    for param in getattr(command, "params", []):
        if isinstance(param, TyperArgument) and not isinstance(param, _Argument):
            param.__class__ = _Argument
    for sub in (getattr(command, "commands", None) or {}).values():
        uniform_help(sub)


class SoftlabGroup(TyperGroup):
    """Resolves core and plugin commands lazily."""

    def _plugin_groups(self) -> dict:
        from softlab.plugins import command_groups

        try:
            return command_groups()
        except Exception:
            return {}

    def list_commands(self, ctx):
        names = set(super().list_commands(ctx)) | set(CORE_COMMANDS) | set(self._plugin_groups())
        return sorted(names)

    def get_command(self, ctx, name):
        cmd = super().get_command(ctx, name)
        if cmd is not None:
            return cmd
        import importlib

        if name in CORE_COMMANDS:
            module = importlib.import_module(CORE_COMMANDS[name][0])
            sub = getattr(module, "app")
            command = typer.main.get_command(sub)
            subcommands = getattr(command, "commands", None) or {}
            uniform_help(command)
            if isinstance(command, TyperGroup) and name in subcommands:
                # a module holding several top-level commands (results: runs/show/export)
                return subcommands[name]
            command.name = name
            return command
        groups = self._plugin_groups()
        if name in groups:
            try:
                sub = groups[name].load()
            except Exception as exc:
                raise click.ClickException(f"plugin command group '{name}' failed to load: {exc}")
            command = typer.main.get_command(sub) if isinstance(sub, typer.Typer) else sub
            uniform_help(command)
            command.name = name
            return command
        return None

    def format_commands(self, ctx, formatter):
        rows = []
        for name, (_, help_text) in sorted(CORE_COMMANDS.items()):
            rows.append((name, help_text))
        core = formatter.section("Commands")
        with core:
            formatter.write_dl(rows)
        groups = self._plugin_groups()
        if groups:
            prows = []
            for name, ep in sorted(groups.items()):
                module = ep.value.split(":")[0]
                text = _module_help(module) or f"commands from {module}"
                prows.append((name, text))
            with formatter.section("Plugin commands"):
                formatter.write_dl(prows)


app = typer.Typer(
    cls=SoftlabGroup,
    add_completion=False,
    rich_markup_mode=None,
    pretty_exceptions_enable=False,
    help="softlab: run soft-interaction experiments from the terminal.\n\n"
    "Write a protocol in YAML, `softlab validate` it, `softlab plan` it, `softlab run` it "
    "on the simulated or real rig, then `softlab show`, `export` or `compare` its results.",
)


@app.callback(invoke_without_command=True)
def _root(
    ctx: typer.Context,
    version: bool = typer.Option(False, "--version", help="Print the version and exit."),
) -> None:
    if version:
        from softlab import __version__

        typer.echo(f"softlab {__version__}")
        raise typer.Exit(0)
    if ctx.invoked_subcommand is None:
        typer.echo(ctx.get_help())
        raise typer.Exit(0)


def main(argv: list[str] | None = None) -> None:
    """Console-script entry: run the CLI, mapping errors to messages and exit codes."""
    from softlab.errors import SoftlabError

    command = typer.main.get_command(app)
    try:
        # non-standalone: typer returns the exit code of typer.Exit instead of raising it
        rv = command.main(args=argv, prog_name="softlab", standalone_mode=False)
        code = rv if isinstance(rv, int) else 0
    except click.ClickException as exc:
        exc.show()
        code = 2
    except typer.Abort:
        sys.stderr.write("aborted\n")
        code = 130
    except SoftlabError as exc:
        for problem in exc.problems:
            sys.stderr.write(f"error: {problem}\n")
        code = exc.exit_code
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        code = 130
    except BrokenPipeError:
        code = 0
    sys.exit(code)


def entry() -> None:
    """The process's entry (the ``softlab`` console script, ``python -m softlab``): `main`, then a quick exit.

    When the command is done, the interpreter's teardown ends with a garbage
    collection that walks every object still alive, tens of thousands after
    pydantic's models and the plugins (``python benchmarks/bench_commands.py``
    times ``validate`` both ways). ``gc.freeze()`` puts them out of its
    reach. They are still freed by reference counting as the modules are
    cleared, and ``atexit`` handlers (``weakref.finalize`` among them) still
    run; only objects caught in reference cycles are left to the operating
    system, which Python never promised to finalize at exit.
    Nothing softlab writes waits on one: files are closed by the code that
    opens them, and the store commits each trial itself (it is crash-safe).
    Not called by ``main``: an in-process caller (a test) keeps a normal
    collector.
    """
    try:
        main()
    finally:
        gc.freeze()

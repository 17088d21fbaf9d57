"""`softlab plugins`: list installed plugins, and `softlab plugins new` to scaffold one."""

from __future__ import annotations

import json
from pathlib import Path

import typer

_PLURAL = {"criterion": "criteria"}
COMMAND_KIND = "command"  # `--kind command`: only the plugin command groups

app = typer.Typer(add_completion=False, invoke_without_command=True, no_args_is_help=False)


@app.callback(invoke_without_command=True)
def plugins(
    ctx: typer.Context,
    as_json: bool = typer.Option(False, "--json", help="Machine-readable output."),
    kind: str = typer.Option(None, "--kind",
                             help="Only this kind (hand, arm, method, ..., or command for the command groups)."),
) -> None:
    """List every plugin with kind, name, summary, version, origin and its options schema."""
    if ctx.invoked_subcommand is not None:
        return
    from softlab.plugins import KINDS, command_groups, get_plugin_manager
    from softlab.errors import PluginError, did_you_mean

    if kind is not None and kind not in KINDS and kind != COMMAND_KIND:
        raise PluginError(f"unknown plugin kind '{kind}'", hint=did_you_mean(kind, [*KINDS, COMMAND_KIND]))
    pm = get_plugin_manager()
    items = [i for i in pm.all() if kind is None or i.kind == kind]
    # command groups are not plugins of a kind: listed with every kind, or alone with --kind command
    groups = command_groups() if kind in (None, COMMAND_KIND) else {}
    if as_json:
        doc = {
            "plugins": [i.to_dict() for i in items],
            "failed": [{"plugin": k, "error": v} for k, v in sorted(pm.failed.items())],
            "commands": [{"name": n, "target": ep.value} for n, ep in sorted(groups.items())],
        }
        typer.echo(json.dumps(doc, indent=2, default=str))
        return
    if not items and kind != COMMAND_KIND:
        typer.echo("no plugins installed" if kind is None else f"no {kind} plugins installed")
    current = None
    for item in items:
        if item.kind != current:
            current = item.kind
            typer.echo(f"\n{_PLURAL.get(current, current + 's')}:")
        version = f" {item.version}" if item.version else ""
        typer.echo(f"  {item.name:<28} {item.summary}  [{item.origin}{version}]")
        props = item.options_schema().get("properties", {})
        if props:
            typer.echo("      options: " + ", ".join(sorted(props)))
    if groups:
        typer.echo("\ncommand groups:")
        for name, ep in sorted(groups.items()):
            typer.echo(f"  softlab {name:<20} {ep.value}")
    for name, err in sorted(pm.failed.items()):
        typer.echo(f"\nwarning: plugin '{name}' failed to load: {err}", err=True)


@app.command("new")
def new(
    kind: str = typer.Argument(..., help="hand, gripper, arm, sensor, world, method, criterion, metric or executor"),
    name: str = typer.Argument(..., help="the plugin's registered name, lower_snake_case, e.g. lab_gripper"),
    directory: Path = typer.Option(Path("."), "--dir", help="where to create the package folder"),
    force: bool = typer.Option(False, "--force", help="overwrite an existing folder"),
) -> None:
    """Scaffold a plugin package (pyproject with the entry point, a class with an Options model, a test)."""
    from softlab.scaffold import scaffold

    target = scaffold(kind, name, directory, force=force)
    typer.echo(f"created {target}")
    typer.echo(f"next: pip install -e {target} && softlab plugins --kind {kind}")

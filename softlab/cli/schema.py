"""`softlab schema`: print the protocol format (or the rig format) as JSON Schema, for editors."""

from __future__ import annotations

import json

import typer

app = typer.Typer(add_completion=False)

SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"


def protocol_schema(rig: bool = False) -> dict:
    """The JSON Schema of the protocol (or rig) format, with $id, title and format version."""
    from softlab.protocol.schema import FORMAT_VERSION, Protocol, Rig

    model = Rig if rig else Protocol
    body = model.model_json_schema()
    kind = "rig" if rig else "protocol"
    head = {
        "$schema": SCHEMA_DIALECT,
        "$id": f"urn:softlab:{kind}:v{FORMAT_VERSION}",
        "title": f"softlab {kind} file, format {FORMAT_VERSION}",
        "x-softlab-format": FORMAT_VERSION,
    }
    body.pop("title", None)
    return {**head, **body}


@app.command()
def schema(
    rig: bool = typer.Option(False, "--rig", help="The rig file format instead of the protocol format."),
) -> None:
    """Print the protocol format as JSON Schema (point your editor's YAML extension at it)."""
    typer.echo(json.dumps(protocol_schema(rig), indent=2))

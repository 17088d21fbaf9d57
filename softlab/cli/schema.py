"""`softlab schema`: print the protocol format (or the rig format) as JSON Schema, for editors."""

from __future__ import annotations

import copy
import json
import re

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


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]", "_", name)


def _embed(schema: dict, defs: dict, prefix: str) -> dict:
    """An Options schema made local: its $defs hoisted under `prefix`, its $refs rewritten."""
    schema = copy.deepcopy(schema)
    own = schema.pop("$defs", {})

    def rewrite(node):
        if isinstance(node, dict):
            ref = node.get("$ref")
            if isinstance(ref, str) and ref.startswith("#/$defs/"):
                node["$ref"] = f"#/$defs/{prefix}__{ref[len('#/$defs/'):]}"
            for v in node.values():
                rewrite(v)
        elif isinstance(node, list):
            for v in node:
                rewrite(v)

    rewrite(schema)
    for name, sub in own.items():
        rewrite(sub)
        defs[f"{prefix}__{name}"] = sub
    return schema


def _variants(pm, kind: str, defs: dict, extra_props: dict | None = None) -> list[dict]:
    from pydantic import BaseModel

    kinds = ("hand", "gripper", "arm", "sensor") if kind == "device" else (kind,)
    out = []
    for k in kinds:
        for item in pm.registry(k).items():
            options = getattr(item.cls, "Options", None)
            if isinstance(options, type) and issubclass(options, BaseModel):
                opts = _embed(options.model_json_schema(), defs, f"{k}_{_safe(item.name)}")
            else:
                opts = {"type": "object", "maxProperties": 0}
            props = {"plugin": {"const": item.name, "description": item.summary}, "options": opts}
            props.update(extra_props or {})
            out.append({"type": "object", "title": f"{k} {item.name}", "properties": props,
                        "required": ["plugin"], "additionalProperties": False})
    return out


def with_plugins(schema: dict, pm, rig: bool = False) -> dict:
    """`schema` with each plugin reference narrowed to the installed plugins and their Options.

    An editor then completes plugin names and each plugin's options; a name
    that is not installed is flagged, as `softlab validate` would.
    """
    schema = copy.deepcopy(schema)
    defs = schema.setdefault("$defs", {})
    if "DeviceSpec" in defs:
        spec = defs["DeviceSpec"]
        keep = {k: v for k, v in spec.get("properties", {}).items() if k not in ("plugin", "options")}
        devices = _variants(pm, "device", defs, keep)
        if devices:
            defs["DeviceSpec"] = {"description": spec.get("description", ""), "anyOf": devices}
    if rig:
        return schema
    props = schema["properties"]
    methods = _variants(pm, "method", defs)
    if methods:
        props["method"] = {"description": props["method"].get("description", "the method"), "anyOf": methods}
    worlds = _variants(pm, "world", defs)
    if worlds:
        props["world"] = {"description": props["world"].get("description", ""), "anyOf": worlds + [{"type": "null"}]}
    criteria = _variants(pm, "criterion", defs)
    if criteria:
        if not any(v["properties"]["plugin"]["const"] == "operator" for v in criteria):
            criteria.append({"type": "object", "properties": {"plugin": {"const": "operator"},
                                                              "options": {"type": "object"}},
                             "required": ["plugin"], "additionalProperties": False})
        props["success"] = {"description": "the success criterion", "anyOf": criteria + [{"type": "null"}]}
    metrics = _variants(pm, "metric", defs)
    if metrics:
        props["metrics"] = {"description": "metrics computed after each trial", "type": "array",
                            "items": {"anyOf": metrics}}
    return schema


@app.command()
def schema(
    rig: bool = typer.Option(False, "--rig", help="The rig file format instead of the protocol format."),
    plugins: bool = typer.Option(False, "--with-plugins",
                                 help="Narrow plugin names and options to the installed plugins."),
) -> None:
    """Print the protocol format as JSON Schema (point your editor's YAML extension at it)."""
    doc = protocol_schema(rig)
    if plugins:
        from softlab.plugins import get_plugin_manager

        doc = with_plugins(doc, get_plugin_manager(), rig)
    typer.echo(json.dumps(doc, indent=2))

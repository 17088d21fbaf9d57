"""docs/protocols.md is kept in step with the schema: every model has a section naming every field."""

import re
from pathlib import Path

from softlab.cli.schema import protocol_schema

DOC = Path(__file__).resolve().parents[2] / "docs" / "protocols.md"


def all_property_names(node) -> set[str]:
    names: set[str] = set()
    if isinstance(node, dict):
        for key, value in node.items():
            if key == "properties" and isinstance(value, dict):
                names.update(value)
            names |= all_property_names(value)
    elif isinstance(node, list):
        for item in node:
            names |= all_property_names(item)
    return names


def sections(text: str) -> dict[str, str]:
    """Model name -> the text from its `<!-- model: X -->` marker to the next marker."""
    parts = re.split(r"<!-- (model: \w+|end of models) -->", text)
    out = {}
    for head, body in zip(parts[1::2], parts[2::2]):
        if head.startswith("model: "):
            out[head[len("model: "):]] = body
    return out


def test_every_schema_field_is_documented():
    text = DOC.read_text(encoding="utf-8")
    missing = sorted(n for n in all_property_names(protocol_schema()) if f"`{n}`" not in text)
    assert not missing, f"docs/protocols.md does not mention: {missing}"


def test_every_model_has_a_section_listing_its_fields():
    schema = protocol_schema()
    models = {"Protocol": schema, **schema["$defs"]}
    docs = sections(DOC.read_text(encoding="utf-8"))
    problems = []
    for name, model in models.items():
        if name not in docs:
            problems.append(f"no '<!-- model: {name} -->' section")
            continue
        for field in model.get("properties", {}):
            if f"`{field}`" not in docs[name]:
                problems.append(f"{name}.{field} is not in its section")
    assert not problems, problems

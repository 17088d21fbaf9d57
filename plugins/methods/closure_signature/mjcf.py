"""A tiny MJCF writer for the hand models (no dependency: the hands are generated from Python, files committed).

Elements are nested lists ``(tag, attrs, children)``; :func:`to_xml` prints
them with stable attribute order and number formatting, so the committed
files in ``devices/hands/`` can be checked byte for byte against the
generator by a test.
"""

from __future__ import annotations

from typing import Any

Element = tuple[str, dict[str, Any], list]


def fmt(v: Any) -> str:
    """Numbers with 6 significant digits, vectors space-separated."""
    if isinstance(v, (list, tuple)):
        return " ".join(fmt(x) for x in v)
    if isinstance(v, float):
        text = f"{v:.6g}"
        return "0" if text == "-0" else text
    return str(v)


def el(tag: str, children: list | None = None, **attrs: Any) -> Element:
    return (tag, {k.rstrip("_"): v for k, v in attrs.items() if v is not None}, children or [])


def to_xml(root: Element, indent: int = 0) -> str:
    tag, attrs, children = root
    pad = "  " * indent
    head = f"{pad}<{tag}" + "".join(f' {k}="{fmt(v)}"' for k, v in attrs.items())
    if not children:
        return head + "/>\n"
    out = head + ">\n"
    for child in children:
        if isinstance(child, str):
            out += f"{pad}  <!-- {child} -->\n"
        else:
            out += to_xml(child, indent + 1)
    return out + f"{pad}</{tag}>\n"

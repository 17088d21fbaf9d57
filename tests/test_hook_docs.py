"""Every hook is documented: its docstring names each argument and says when it fires; docs/plugins.md has a
section with an example for it (as datasette's documentation test does)."""

import inspect
import re
from pathlib import Path

import pytest

import softlab.hookspecs as hookspecs

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / "docs" / "plugins.md").read_text(encoding="utf-8")
HOOKS = sorted(n for n, f in vars(hookspecs).items()
               if callable(f) and hasattr(f, "softlab_spec"))


def test_the_hooks_are_found():
    assert {"register_methods", "validate_protocol", "trial_finished", "doctor_checks"} <= set(HOOKS)


@pytest.mark.parametrize("name", HOOKS)
def test_each_hook_docstring_names_its_arguments_and_when_it_fires(name):
    fn = getattr(hookspecs, name)
    doc = inspect.getdoc(fn) or ""
    for arg in inspect.signature(fn).parameters:
        assert f":param {arg}:" in doc, f"{name}: argument '{arg}' is not described"
        assert inspect.signature(fn).parameters[arg].annotation is not inspect.Parameter.empty
    assert "Fires" in doc, f"{name}: the docstring does not say when the hook fires"


@pytest.mark.parametrize("name", HOOKS)
def test_each_hook_has_a_section_and_an_example_in_the_plugin_guide(name):
    ref = DOC.split("## Hook reference", 1)
    assert len(ref) == 2, "docs/plugins.md has no 'Hook reference' section"
    sections = re.split(r"^### ", ref[1].split("\n## ", 1)[0], flags=re.M)
    mine = [s for s in sections if s.startswith(f"`{name}`")]
    assert mine, f"docs/plugins.md's hook reference has no section for `{name}`"
    assert re.search(rf"```python\n@hookimpl\ndef {name}\(", mine[0]), f"`{name}`'s section has no example"


def test_every_section_of_the_reference_is_a_hook():
    ref = DOC.split("## Hook reference", 1)[1].split("\n## ", 1)[0]
    named = re.findall(r"^### `(\w+)`", ref, flags=re.M)
    assert sorted(named) == HOOKS

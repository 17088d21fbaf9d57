"""House rules checked on the source tree: docstrings, layering, module size."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = [ROOT / "softlab", ROOT / "plugins"]  # plugins/ imports as softlab_plugins


def python_files():
    for pkg in PACKAGES:
        yield from sorted(pkg.rglob("*.py"))


@pytest.mark.parametrize("path", list(python_files()), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_module_has_a_docstring(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    if path.name == "__init__.py" and not tree.body:
        return  # empty package markers
    assert ast.get_docstring(tree), f"{path.relative_to(ROOT)} has no module docstring"


def imported_modules(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module


def test_core_never_imports_the_builtin_plugins():
    offenders = []
    for path in sorted((ROOT / "softlab").rglob("*.py")):
        for mod in imported_modules(path):
            if mod.split(".")[0] == "softlab_plugins":
                offenders.append(f"{path.relative_to(ROOT)} imports {mod}")
    assert not offenders, offenders


def test_only_the_tui_imports_textual():
    offenders = []
    for path in python_files():
        rel = path.relative_to(ROOT)
        if rel.parts[:2] == ("softlab", "tui"):
            continue
        for mod in imported_modules(path):
            if mod.split(".")[0] == "textual":
                offenders.append(f"{rel} imports {mod}")
    assert not offenders, offenders


def test_every_package_directory_is_listed_in_pyproject():
    """plugins/ is mapped to softlab_plugins, so pyproject lists packages by hand."""
    import tomllib

    conf = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    assert conf["package-dir"] == {"softlab": "softlab", "softlab_plugins": "plugins"}
    on_disk = set()
    for top, name in (("softlab", "softlab"), ("plugins", "softlab_plugins")):
        for init in (ROOT / top).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / top).parts
            on_disk.add(".".join((name, *rel)))
    assert set(conf["packages"]) == on_disk


def test_no_softlab_plugins_directory_at_the_top():
    """The design card's layout: built-ins in plugins/, no second copy."""
    assert (ROOT / "plugins" / "__init__.py").is_file()
    assert not (ROOT / "softlab_plugins").exists()


MAX_LINES = 600


@pytest.mark.parametrize("path", list(python_files()), ids=lambda p: str(p.relative_to(ROOT)))
def test_a_module_over_600_lines_states_why(path):
    """A module stays readable in one sitting; a longer one says why in its docstring ("Size: ...")."""
    text = path.read_text(encoding="utf-8")
    lines = text.count("\n")
    if lines <= MAX_LINES:
        return
    doc = ast.get_docstring(ast.parse(text)) or ""
    assert "Size:" in doc, (f"{path.relative_to(ROOT)} has {lines} lines (> {MAX_LINES}); split it or say why "
                            "in its docstring with a line starting 'Size:'")


# the core's layers, lowest first: a module may import from its own layer and those below it
LAYERS = [
    {"errors", "api", "hookspecs", "states", "lazyimport"},
    {"plugins", "plugin_cache", "protocol", "hardware", "store", "analysis"},
    {"engine"},
    {"cli", "tui", "report", "reproduce", "testing", "testing_net", "scaffold", "__main__"},
]


def _layer(part: str) -> int:
    for i, names in enumerate(LAYERS):
        if part in names:
            return i
    raise AssertionError(f"softlab.{part} is in no layer of tests/test_structure.py")


def test_no_core_module_imports_from_a_layer_above_it():
    """protocol/ and hardware/ sit below the engine: the contract types live in softlab/api.py, not engine/."""
    offenders = []
    for path in sorted((ROOT / "softlab").rglob("*.py")):
        rel = path.relative_to(ROOT / "softlab").parts
        if rel == ("__init__.py",):
            continue
        mine = _layer(rel[0].removesuffix(".py"))
        tree = ast.parse(path.read_text(encoding="utf-8"))
        typing_only = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                typing_only |= {id(n) for n in ast.walk(node)}
        for node in ast.walk(tree):
            if id(node) in typing_only or not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            mods = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
            for mod in mods:
                parts = mod.split(".")
                if parts[0] != "softlab" or len(parts) < 2:
                    continue
                if rel[:2] == ("engine", "api.py") and mod == "softlab.api":
                    continue
                if _layer(parts[1]) > mine:
                    offenders.append(f"softlab/{'/'.join(rel)} imports {mod}")
    assert not offenders, offenders

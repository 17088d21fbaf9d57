"""The libyaml fast path of softlab.protocol.yamlsrc against the pure-Python reference loader.

The fast loader takes libyaml's events and composes them with PyYAML's own
(Python) composer; a text with a YAML error is parsed again by the reference
loader. So for every file the result must be the same: the data, the line and
column of every key and value, and the problems, word for word.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
import yaml

from softlab.protocol import yamlsrc

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.skipif(yamlsrc._CLoader is None, reason="this PyYAML was built without libyaml")


def _both(text: str):
    fast = yamlsrc.parse(text, "f.yaml")
    saved = yamlsrc._CLoader
    yamlsrc._CLoader = None
    try:
        ref = yamlsrc.parse(text, "f.yaml")
    finally:
        yamlsrc._CLoader = saved
    return fast, ref


def _same(fast, ref):
    (fs, fp), (rs, rp) = fast, ref
    assert fs.data == rs.data
    assert fs.values == rs.values and fs.keys == rs.keys and fs.rejected == rs.rejected
    assert [str(p) for p in fp] == [str(p) for p in rp]


def _tracked_yaml() -> list[str]:
    out = subprocess.run(["git", "ls-files", "*.yaml", "*.yml"], cwd=ROOT, capture_output=True, text=True)
    return [f for f in out.stdout.split() if f] if out.returncode == 0 else []


def test_a_wheel_with_libyaml_gets_the_fast_loader():
    # PyYAML's wheels ship libyaml; a silent fall-back would lose the speed-up unnoticed
    assert yaml.__with_libyaml__ is True and yamlsrc._CLoader is not None


def test_every_yaml_file_in_the_project_reads_the_same_through_both_loaders():
    files = _tracked_yaml() or [str(p.relative_to(ROOT)) for p in (ROOT / "protocols").rglob("*.yaml")]
    assert len(files) > 20
    read = 0
    for f in files:
        try:
            text = (ROOT / f).read_text(encoding="utf-8")
        except UnicodeDecodeError:  # a hostile fixture: refused before parsing
            continue
        _same(*_both(text))
        try:  # and the fast path itself took it (no fall-back hides a fault in it)
            yamlsrc._CLoader(text).get_single_node()
            read += 1
        except (yaml.YAMLError, yamlsrc._TooDeep):  # hostile fixtures
            pass
    assert read > 20


@pytest.mark.parametrize("text", [
    # syntax errors: the fast parser refuses, the reference one words them
    "a: [1, 2\n",
    "a: b: c\n",
    "a:\n  - 1\n - 2\n",
    "a: 'unterminated\n",
    "\tkey: 1\n",
    "a: 1\n---\nb: 2\n",
    "a: \x07\n",
    "é: ü\nb: \x01\n",
    "a: &x 1\nb: &x 2\n",
    "a: *nowhere\n",
    "a: !!python/object:os.system ls\n",
    # the composer's and the converter's own problems
    "[" * (yamlsrc.MAX_DEPTH + 5) + "]" * (yamlsrc.MAX_DEPTH + 5) + "\n",
    "a: &a [1, 2]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]\nc: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]\n"
    "d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c]\ne: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]\n"
    "f: [*e, *e, *e, *e, *e, *e, *e, *e, *e, *e]\n",
    "a: 1\na: 2\n",
    "x: .nan\ny: 1e999\nz: [.inf, -.inf]\n",
    "levels: [no, on, yes, off, 010, 0x1f, 0o17, 1:30, 2024-01-01, ~, null, '', !!str 5, !!int '7']\n",
    "base: &b {x: 1}\nder: {<<: *b, y: 2}\nagain: {<<: [*b], z: 3}\nself: &m {<<: *m}\n",
    "? [a, b]\n: 1\n",
    "text: |\n  two\n  lines\nfolded: >\n  one\n  line\n\n  para\n",
    "",
    "# only a comment\n",
    "key: \"\\u00e9\\t\\x41\"\n",
])
def test_hand_written_texts_read_the_same_through_both_loaders(text):
    _same(*_both(text))


def test_a_syntax_error_is_placed_in_characters_not_bytes():
    # libyaml counts a reader error's place in bytes; the reference loader's column is in characters
    (src, probs), _ = _both("ééé: \x01\n")
    assert len(probs) == 1 and (probs[0].where.line, probs[0].where.column) == (1, 6)

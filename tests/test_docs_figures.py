"""Performance figures in README.md and docs/ come from named benchmarks under benchmarks/.

The rule (docs/architecture.md, "Performance figures"): every speed, rate or
cost the documentation quotes is printed by a benchmark command named beside
it. These tests check what can be checked without timing anything:

- every ``benchmarks/<name>.py`` the README or a docs page names exists;
- each of them accepts ``--help`` (prints its usage, exits 0, measures nothing);
- every section that quotes a performance figure (a rate such as
  postures/s or trials/s, a ratio to real time, a cost per step or per
  event, a p50/p99) names at least one benchmark command.
"""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BENCH = re.compile(r"benchmarks/([\w-]+\.py)")
#: what a performance figure looks like (science values such as "a 40 ms lag" do not match)
FIGURE = re.compile(
    r"\d[\d,. ]*\s*(postures|trials|events|event documents|documents|rows|steps|frames)/s\b"
    r"|\d[\d.]*\s*[×x]\s*(real time|faster|slower)\b"
    r"|(faster|slower) than real time"
    r"|\d[\d.]*\s*(µs|us|ms)\s+(per|each)\b"
    r"|\bp(50|95|99)\b\s*(≈|=|\d)"
)


def sections(path: Path):
    """(heading, text) for each section of a Markdown file (headings of any level)."""
    parts = re.split(r"(?m)^(#{1,6} .*)$", path.read_text(encoding="utf-8"))
    head = "(top)"
    out = []
    for chunk in parts:
        if re.match(r"#{1,6} ", chunk):
            head = chunk.strip()
        else:
            out.append((head, chunk))
    return out


def named_benchmarks() -> list[str]:
    return sorted({m for p in DOCS for m in BENCH.findall(p.read_text(encoding="utf-8"))})


def test_docs_name_benchmarks():
    assert len(named_benchmarks()) >= 5


@pytest.mark.parametrize("name", named_benchmarks())
def test_named_benchmark_exists_and_answers_help(name):
    path = ROOT / "benchmarks" / name
    assert path.is_file(), f"the docs name benchmarks/{name}, which does not exist"
    out = subprocess.run([sys.executable, str(path), "--help"], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "usage" in out.stdout.lower(), f"benchmarks/{name} --help printed no usage: {out.stdout[:300]!r}"


def test_every_section_with_a_performance_figure_names_its_benchmark():
    missing = []
    for path in DOCS:
        for head, text in sections(path):
            lines = [ln.strip() for ln in text.splitlines() if FIGURE.search(ln)]
            if lines and not BENCH.search(text):
                missing.append(f"{path.name} / {head}: {lines[0][:100]}")
    assert not missing, "performance figures without a benchmark command in their section:\n" + "\n".join(missing)


def test_the_figure_pattern_tells_performance_from_science():
    """The check above is only as good as its pattern: it sees rates and costs, not physical constants."""
    for perf in ("248,271 postures/s", "23.1x real time", "508x faster", "≈ 54 µs per tick", "p99 ≈ 12 µs",
                 "roughly 90 000 trials/s", "faster than real time"):
        assert FIGURE.search(perf), perf
    for science in ("a 40 ms velocity lag", "the 1 ms cycle", "0.15 s first-order lag", "20 ms without a sample",
                    "1.8 s simulated", "K = (0.1037, 5.680 s⁻¹)"):
        assert not FIGURE.search(science), science

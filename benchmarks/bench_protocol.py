"""Protocol language benchmark: loading with locations vs plain YAML, batch seeds vs SeedSequence, expansion.

Run: python benchmarks/bench_protocol.py
Prints each measurement side by side with its baseline, measured in the same run.
"""

from __future__ import annotations

import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def best(fn, repeat: int = 5, number: int = 1) -> float:
    """Best wall time of `number` calls, over `repeat` tries (s per call)."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return min(times)


def main() -> None:
    import numpy as np
    import yaml

    from softlab.protocol.schedule import expand
    from softlab.protocol.schema import Protocol
    from softlab.protocol.seeds import trial_seed, trial_seeds
    from softlab.protocol import yamlsrc
    from softlab.protocol.yamlsrc import parse

    files = sorted((ROOT / "protocols").rglob("*.yaml"), key=lambda p: p.stat().st_size)
    path = files[-1] if files else None
    text = path.read_text(encoding="utf-8") if path else "format: 1\nname: x\n"
    print(f"protocol file: {path.relative_to(ROOT) if path else '(inline)'} ({len(text)} characters)")

    t_ours = best(lambda: parse(text, "p.yaml"), number=20)
    t_py = best(lambda: yaml.load(text, Loader=yaml.SafeLoader), number=20)
    c_loader = getattr(yaml, "CSafeLoader", None)
    fast, yamlsrc._CLoader = yamlsrc._CLoader, None  # softlab's reference path: PyYAML's pure-Python parser
    try:
        t_ref = best(lambda: parse(text, "p.yaml"), number=20)
    finally:
        yamlsrc._CLoader = fast
    print(f"parse with line/column map     {t_ours * 1e3:8.2f} ms   ({'libyaml events' if fast else 'pure Python'})")
    print(f"the same, pure-Python parser   {t_ref * 1e3:8.2f} ms   speed-up = {t_ref / t_ours:.1f}x")
    print(f"yaml.safe_load (pure Python)   {t_py * 1e3:8.2f} ms   ratio ours/pure = {t_ours / t_py:.2f}")
    if c_loader is not None:
        t_c = best(lambda: yaml.load(text, Loader=c_loader), number=20)
        print(f"yaml CSafeLoader (libyaml)     {t_c * 1e3:8.2f} ms   ratio ours/libyaml = {t_ours / t_c:.2f}")

    n = 20_000
    p_idx = np.arange(n) // 200
    t_idx = np.arange(n)
    t_batch = best(lambda: trial_seeds(7, p_idx, t_idx), repeat=3)
    t_scalar = best(lambda: [trial_seed(7, int(a), int(b)) for a, b in zip(p_idx, t_idx)], repeat=1)
    assert trial_seeds(7, p_idx[:500], t_idx[:500]) == [trial_seed(7, int(a), int(b))
                                                         for a, b in zip(p_idx[:500], t_idx[:500])]
    print(f"{n} trial seeds, batch         {t_batch * 1e3:8.1f} ms")
    print(f"{n} trial seeds, SeedSequence  {t_scalar * 1e3:8.1f} ms   speed-up = {t_scalar / t_batch:.0f}x")

    doc = {
        "format": 1, "name": "bench", "rig": {"devices": {}}, "method": {"plugin": "m"},
        "variables": {"method": {"levels": ["EP", "SP"]}, "box": {"levels": ["s", "m", "l"]}},
        "participants": {"count": 40},
        "counterbalance": {"variable": "method", "scheme": "latin_square"},
        "blinding": {"variables": ["method"]},
        "phases": [{"name": "train", "cross": ["method"], "levels": {"box": ["m"]}, "repetitions": 50,
                    "order": "alternating"},
                   {"name": "test", "repetitions": 100, "order": "random"}],
    }
    proto = Protocol.model_validate(doc)
    t_exp = best(lambda: expand(proto), repeat=3)
    count = len(expand(proto).trials)
    print(f"expand {count} trials            {t_exp * 1e3:8.1f} ms   (lazy: trial records are built on access)")
    t_all = best(lambda: list(expand(proto).trials), repeat=3)
    print(f"expand + build all {count} records {t_all * 1e3:8.1f} ms   {count / t_all:,.0f} trials/s")


if __name__ == "__main__":
    import argparse

    argparse.ArgumentParser(description=__doc__.split("\n")[0]).parse_args()
    main()

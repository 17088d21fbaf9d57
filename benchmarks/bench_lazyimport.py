"""softlab.lazyimport's stand-in against the module itself: an attribute lookup after first use, and the first use.

A plugin module binds ``np = module("numpy")``; its hot paths then look up
``np.zeros`` and the like at every call. This prints, side by side in one
run, the cost of one such lookup through

- numpy itself (``import numpy as np``, what the module did before);
- softlab's stand-in after its first use (a plain module object by then);
- the stand-in as it was first built, a ``types.ModuleType`` subclass with a
  class-level ``__getattr__`` that stays one (CPython then routes every
  lookup through a slower slot): what switching the class saves;

each the fastest of ``--repeat`` rounds of ``--n`` lookups, with their
ratios to numpy's, and the one-time cost of the first use (the namespace
taken over from numpy, already imported).

    python benchmarks/bench_lazyimport.py [--n 1000000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import sys
import time
import timeit
import types


class _Subclass(types.ModuleType):
    """The stand-in's first design: numpy's namespace copied in, the subclass kept."""

    def __getattr__(self, attr):
        real = sys.modules[self.__name__]
        for key, value in real.__dict__.items():
            if key not in ("__name__", "__spec__", "__loader__"):
                self.__dict__.setdefault(key, value)
        return getattr(real, attr)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=1_000_000, help="lookups per round")
    ap.add_argument("--repeat", type=int, default=5, help="rounds (the fastest is kept)")
    a = ap.parse_args()
    if a.n < 1 or a.repeat < 1:
        ap.error("--n and --repeat must be at least 1")
    import numpy

    from softlab.lazyimport import _Deferred

    firsts = []
    for _ in range(a.repeat):
        fresh = _Deferred("numpy")
        t0 = time.perf_counter()
        fresh.zeros  # noqa: B018 - the first use: the namespace is taken over
        firsts.append(time.perf_counter() - t0)
    stand_in = _Deferred("numpy")
    stand_in.zeros  # noqa: B018
    assert type(stand_in) is types.ModuleType
    old = _Subclass("numpy")
    old.zeros  # noqa: B018
    rows = {"numpy itself": numpy, "stand-in after first use": stand_in, "stand-in kept a subclass (before)": old}
    best = {}
    for _ in range(a.repeat):  # interleaved rounds: drift hits every row alike
        for name, m in rows.items():
            t = timeit.timeit("m.zeros", globals={"m": m}, number=a.n)
            best[name] = min(best.get(name, t), t)
    base = best["numpy itself"]
    print(f"np.zeros lookup, fastest of {a.repeat} rounds of {a.n}:")
    for name, t in best.items():
        print(f"  {name:<36} {t / a.n * 1e9:6.1f} ns   {t / base:5.2f}x numpy's")
    print(f"  first use (namespace taken over)     {min(firsts) * 1e6:6.1f} us once per stand-in")
    return 0


if __name__ == "__main__":
    sys.exit(main())

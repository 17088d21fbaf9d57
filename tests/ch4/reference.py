"""Reference runs of the ch. 4 sim trials through the engine: their metrics and a digest of every recorded stream.

The ch. 4 method was restructured (devices only, a trial object) with the
promise that its sim trials run identically. This module runs a few trials of
the three ch. 4 protocols (reduced: fewer trials, never shorter ones) through
``run_protocol`` and the store, and reduces each trial to its outcome, its
metrics and a SHA-256 of every stream's float64 bytes as read back from the
store. ``python -m tests.ch4.reference`` prints the digests (one line per
trial, then one over all); ``--write`` refreshes ``reference_ch4.json``, which
``test_reference.py`` compares against.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PINNED = Path(__file__).with_name("reference_ch4.json")

# (label, protocol file, edits of its YAML mapping): full-length trials, fewer of them
CASES = [
    ("characterization", "ch4_characterization.yaml",
     {"phases.0.repetitions": 1}),
    ("pick_and_place", "ch4_pick_and_place.yaml",
     {"participants.count": 2, "phases": "test_only"}),
    ("sensitivity", "ch4_sensitivity.yaml",
     {"variables.task.levels": ["pick_and_place"]}),
]
# what test_reference.py runs (a few seconds): the same trials as the first ones of CASES
SUBSET = [
    ("characterization", "ch4_characterization.yaml",
     {"phases.0.repetitions": 1, "variables.task.levels": ["x"]}),
    ("pick_and_place", "ch4_pick_and_place.yaml",
     {"participants.count": 1, "phases": "test_only"}),
]
STREAMS = ("wrench", "twist", "plate", "status", "box")


def platform_key() -> dict:
    """What the bits of a sim trial depend on beyond this code: the trial's path is pure-Python float
    arithmetic except a few 3x3 products and norms through numpy's BLAS (the virtual operator's impedance
    and placement check), numpy's random streams and libm; BLAS picks its kernel by the CPU's features."""
    import platform

    import numpy as np

    cfg = np.show_config(mode="dicts")
    blas = (cfg.get("Build Dependencies") or {}).get("blas") or {}
    return {"machine": platform.machine(), "python": platform.python_version(), "libc": list(platform.libc_ver()),
            "numpy": np.__version__, "blas": f"{blas.get('name')} {blas.get('version')}",
            "simd": sorted((cfg.get("SIMD Extensions") or {}).get("found") or [])}


def _edit(data: dict, edits: dict) -> dict:
    for key, value in edits.items():
        if key == "phases" and value == "test_only":
            data["phases"] = [p for p in data["phases"] if p["name"] == "test"]
            continue
        node = data
        *path, last = key.split(".")
        for part in path:
            node = node[int(part)] if isinstance(node, list) else node[part]
        if isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value
    return data


def protocol_file(tmp: Path, label: str, name: str, edits: dict) -> Path:
    import yaml

    data = yaml.safe_load((ROOT / "protocols" / name).read_text())
    data["rig"] = str(ROOT / "devices" / "rigs" / "ch4_sawyer_ft.yaml")
    out = tmp / f"{label}.yaml"
    out.write_text(yaml.safe_dump(_edit(data, edits), sort_keys=False))
    return out


def run_case(tmp: Path, label: str, name: str, edits: dict, seed: int = 7) -> list[dict]:
    """One reduced protocol through the engine: per trial its outcome, metrics and stream digests."""
    import numpy as np

    from softlab.engine.runner import run_protocol
    from softlab.store.read import read_store

    path = protocol_file(tmp, label, name, edits)
    store = tmp / f"{label}.sqlite"
    rid = run_protocol(path, store=store, seed=seed)
    reader = read_store(store)
    out = []
    for row in reader.trial_rows(rid):
        digests = {}
        for stream in STREAMS:
            df = reader.stream(rid, stream, index=row["index"], attempt=row["attempt"])
            cols = [c for c in df.columns if c not in ("index", "attempt")]
            data = np.ascontiguousarray(df[cols].to_numpy(dtype=np.float64))
            h = hashlib.sha256(",".join(cols).encode())
            h.update(data.tobytes())
            digests[stream] = {"rows": int(data.shape[0]), "sha256": h.hexdigest()}
        out.append({
            "case": label, "index": row["index"], "attempt": row["attempt"], "status": row["status"],
            "outcome": row["outcome"], "success": row["success"],
            "metrics": {k: float(v) for k, v in sorted(row["metrics"].items())},
            "streams": digests,
        })
    reader.close()
    return out


def run_all(tmp: Path) -> list[dict]:
    rows = []
    for label, name, edits in CASES:
        rows.extend(run_case(tmp, label, name, edits))
    return rows


def digest(rows: list[dict]) -> str:
    """One SHA-256 over every trial's outcome, metrics (their float64 bits, as repr) and stream digests."""
    return hashlib.sha256(json.dumps(rows, sort_keys=True).encode()).hexdigest()


def main(argv: list[str]) -> int:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        rows = run_all(Path(tmp))
    for r in rows:
        s = " ".join(f"{k}={v['sha256'][:12]}({v['rows']})" for k, v in r["streams"].items())
        print(f"{r['case']:16s} trial {r['index']} {r['outcome']:10s} {s}")
    print(f"all: {digest(rows)}")
    if "--write" in argv:
        PINNED.write_text(json.dumps({"digest": digest(rows), "platform": platform_key(), "trials": rows},
                                     indent=1, sort_keys=True) + "\n")
        print(f"wrote {PINNED.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

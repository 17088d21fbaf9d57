"""Readers of reference-point trajectories from a lab: TRC (Motion Analysis / OpenSim) and long CSV.

Both return :class:`MarkerData` in SI (metres). Short gaps (up to
``max_gap`` consecutive missing frames inside a marker's recording) are
filled by linear interpolation and listed in ``filled``; longer gaps, gaps at
the start or end, and markers with no samples are errors that name the
marker and the frames. Every error is a SoftlabError with the file and line.

TRC layout (tab-separated)::

    PathFileType  4  (X/Y/Z)  name.trc
    DataRate CameraRate NumFrames NumMarkers Units OrigDataRate OrigDataStartFrame OrigNumFrames
    100 100 3 2 mm 100 1 3
    Frame#  Time  M1  <blank>  <blank>  M2 ...
    <blank> <blank> X1 Y1 Z1 X2 Y2 Z2
    1  0.00  x y z x y z
    ...

Long CSV: a header with ``frame, point, x, y, z`` (any order, any case;
``marker`` is accepted for ``point``, an optional ``t``/``time`` column), one
row per point per frame; units from the ``units`` argument.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from softlab.errors import Location, SoftlabError, did_you_mean

UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}
MAX_GAP = 10  # frames


@dataclass
class MarkerData:
    """Trajectories of named points: ``positions`` (n_frames, n_points, 3) in metres."""

    names: list[str]
    frames: np.ndarray  # frame numbers as in the file
    times: np.ndarray | None  # s
    positions: np.ndarray
    rate: float | None = None  # Hz
    units_in_file: str = "m"
    source: str = ""
    filled: dict[str, list[tuple[int, int]]] = field(default_factory=dict)  # marker -> [(first, last) frame numbers]

    def select(self, points: list[str] | None) -> "MarkerData":
        """Only the named points, in the order given (unknown names: an error with a hint)."""
        if not points:
            return self
        idx = []
        for p in points:
            if p not in self.names:
                raise SoftlabError(f"no point '{p}' in {self.source}", Location(self.source), did_you_mean(p, self.names))
            idx.append(self.names.index(p))
        return MarkerData([self.names[i] for i in idx], self.frames, self.times, self.positions[:, idx],
                          self.rate, self.units_in_file, self.source,
                          {k: v for k, v in self.filled.items() if k in points})

    def frame_index(self, frame: int) -> int:
        """Index of a frame number of the file."""
        hits = np.nonzero(self.frames == frame)[0]
        if not len(hits):
            raise SoftlabError(
                f"frame {frame} is not in {self.source} (frames {int(self.frames[0])}..{int(self.frames[-1])})",
                Location(self.source),
            )
        return int(hits[0])


def _unit_scale(unit: str, where: Location) -> float:
    u = unit.strip().lower()
    if u in ("millimeters", "millimetres"):
        u = "mm"
    if u in ("meters", "metres"):
        u = "m"
    if u not in UNITS:
        raise SoftlabError(f"unknown length unit '{unit}'", where, "use mm, cm or m")
    return UNITS[u]


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Inclusive index ranges where mask is True."""
    out, start = [], None
    for i, m in enumerate(mask):
        if m and start is None:
            start = i
        elif not m and start is not None:
            out.append((start, i - 1))
            start = None
    if start is not None:
        out.append((start, len(mask) - 1))
    return out


def fill_gaps(data: MarkerData, max_gap: int = MAX_GAP) -> MarkerData:
    """Linearly interpolate interior gaps of ≤ max_gap frames; any other gap is an error naming it."""
    pos = data.positions.copy()
    filled: dict[str, list[tuple[int, int]]] = {}
    problems = []
    for j, name in enumerate(data.names):
        missing = ~np.isfinite(pos[:, j]).all(axis=1)
        if missing.all():
            problems.append(f"marker '{name}' has no samples")
            continue
        for a, b in _runs(missing):
            fa, fb = int(data.frames[a]), int(data.frames[b])
            if a == 0 or b == len(missing) - 1:
                problems.append(f"marker '{name}' is missing at the {'start' if a == 0 else 'end'}, frames {fa}-{fb}")
            elif b - a + 1 > max_gap:
                problems.append(f"marker '{name}' is missing for {b - a + 1} frames ({fa}-{fb}), more than {max_gap}")
            else:
                w = (np.arange(a, b + 1) - (a - 1)) / (b + 1 - (a - 1))
                pos[a : b + 1, j] = pos[a - 1, j] * (1 - w[:, None]) + pos[b + 1, j] * w[:, None]
                filled.setdefault(name, []).append((fa, fb))
    if problems:
        raise SoftlabError(
            "; ".join(problems[:5]) + (f" (and {len(problems) - 5} more)" if len(problems) > 5 else ""),
            Location(data.source),
            f"gaps of up to {max_gap} frames are interpolated; choose other --points or a --frames window, or raise --max-gap",
        )
    data.positions = pos
    data.filled = filled
    return data


def _float(text: str) -> float:
    """A coordinate: empty, ``nan``, ``na`` or ``-`` is a missing sample; anything else a finite number.

    An infinite value (``inf``, ``1e999``) is a damaged file, not a gap: it is refused rather than
    interpolated over.
    """
    text = text.strip()
    if not text or text.lower() in ("nan", "na", "-"):
        return np.nan
    x = float(text)
    if not np.isfinite(x):
        raise ValueError(f"{text[:40]!r} is not a finite number")
    return x


def _frame(text: str) -> int:
    """A frame number: a whole, finite number of modest size."""
    x = float(text)
    if not np.isfinite(x) or x != int(x) or abs(x) > 2**31:
        raise ValueError(f"frame number {text.strip()[:40]!r} is not a whole number below 2^31")
    return int(x)


def read_trc(path: str | Path, max_gap: int = MAX_GAP, points: list[str] | None = None) -> MarkerData:
    """A TRC file (Motion Analysis / OpenSim) in metres, short gaps filled."""
    path = Path(path)
    src = str(path)
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise SoftlabError(f"cannot read {src}: {exc.strerror or exc}", Location(src)) from None
    if not lines or not lines[0].startswith("PathFileType"):
        raise SoftlabError("not a TRC file: the first line must start with 'PathFileType'", Location(src, 1, 1),
                           "export the trajectories as TRC, or give a long CSV (frame, point, x, y, z)")
    if len(lines) < 5:
        raise SoftlabError("TRC header is incomplete: 5 header lines expected", Location(src, len(lines)))
    keys = lines[1].split("\t")
    vals = lines[2].split("\t")
    header = {k.strip(): v.strip() for k, v in zip(keys, vals)}
    for key in ("DataRate", "NumFrames", "NumMarkers", "Units"):
        if key not in header:
            raise SoftlabError(f"TRC header lacks '{key}'", Location(src, 2), "line 2 names the fields of line 3")
    try:
        rate = float(header["DataRate"])
        n_markers = _frame(header["NumMarkers"])
    except ValueError:
        raise SoftlabError("TRC header values on line 3 are not numbers", Location(src, 3)) from None
    if not (np.isfinite(rate) and rate > 0):
        raise SoftlabError(f"TRC DataRate is {header['DataRate']!r}: a positive, finite rate (Hz) is expected",
                           Location(src, 3, path=("DataRate",)))
    if n_markers < 1:
        raise SoftlabError(f"TRC NumMarkers is {n_markers}: at least one marker is expected",
                           Location(src, 3, path=("NumMarkers",)))
    scale = _unit_scale(header["Units"], Location(src, 3, path=("Units",)))
    name_cells = lines[3].split("\t")
    names = [c.strip() for c in name_cells[2:] if c.strip()]
    if len(names) != n_markers:
        raise SoftlabError(
            f"line 4 names {len(names)} markers but NumMarkers is {n_markers}", Location(src, 4)
        )
    frames, times, rows = [], [], []
    for lineno, line in enumerate(lines[5:], start=6):
        if not line.strip():
            continue
        cells = line.split("\t")
        try:
            frame = _frame(cells[0])
            t = _float(cells[1]) if len(cells) > 1 else np.nan
            coords = [_float(c) for c in cells[2 : 2 + 3 * n_markers]]
        except ValueError as exc:
            raise SoftlabError(f"bad number in a TRC data row: {exc}", Location(src, lineno)) from None
        if len(cells) > 2 + 3 * n_markers and any(c.strip() for c in cells[2 + 3 * n_markers :]):
            raise SoftlabError(
                f"data row has {len(cells) - 2} coordinates, more than 3 × {n_markers} markers", Location(src, lineno)
            )
        coords += [np.nan] * (3 * n_markers - len(coords))  # trailing missing markers are left out
        frames.append(frame)
        times.append(t)
        rows.append(coords)
    if len(rows) < 2:
        raise SoftlabError("the TRC file has fewer than 2 frames", Location(src))
    pos = np.asarray(rows, float).reshape(len(rows), n_markers, 3) * scale
    data = MarkerData(names, np.asarray(frames), np.asarray(times), pos, rate, header["Units"], src)
    return fill_gaps(data.select(points), max_gap)


def read_csv(path: str | Path, units: str = "m", max_gap: int = MAX_GAP, points: list[str] | None = None) -> MarkerData:
    """A long CSV (frame, point, x, y, z[, t]) in metres, short gaps filled."""
    path = Path(path)
    src = str(path)
    scale = _unit_scale(units, Location(src))
    try:
        fh = path.open(newline="", encoding="utf-8", errors="replace")
    except OSError as exc:
        raise SoftlabError(f"cannot read {src}: {exc.strerror or exc}", Location(src)) from None
    with fh:
        reader = csv.reader(fh)
        try:
            head = [h.strip().lower() for h in next(reader)]
        except StopIteration:
            raise SoftlabError("the CSV file is empty", Location(src, 1)) from None
        head = ["point" if h == "marker" else "t" if h == "time" else h for h in head]
        need = ["frame", "point", "x", "y", "z"]
        missing = [c for c in need if c not in head]
        if missing:
            raise SoftlabError(
                f"CSV header lacks column(s) {', '.join(missing)}", Location(src, 1),
                "expected a long CSV with columns frame, point, x, y, z (one row per point per frame)",
            )
        col = {c: head.index(c) for c in need + (["t"] if "t" in head else [])}
        samples: dict[tuple[int, str], tuple[float, float, float]] = {}
        times: dict[int, float] = {}
        names: list[str] = []
        for lineno, row in enumerate(reader, start=2):
            if not row or not any(c.strip() for c in row):
                continue
            if len(row) < len(head):
                raise SoftlabError(f"row has {len(row)} fields, the header {len(head)}", Location(src, lineno))
            try:
                frame = _frame(row[col["frame"]])
                xyz = tuple(_float(row[col[c]]) for c in "xyz")
                if "t" in col:
                    times[frame] = _float(row[col["t"]])
            except ValueError as exc:
                raise SoftlabError(f"bad number: {exc}", Location(src, lineno)) from None
            name = row[col["point"]].strip()
            if name not in names:
                names.append(name)
            if (frame, name) in samples:
                raise SoftlabError(f"point '{name}' appears twice in frame {frame}", Location(src, lineno))
            samples[(frame, name)] = xyz
    if not samples:
        raise SoftlabError("the CSV file has no data rows", Location(src))
    frames = np.array(sorted({f for f, _ in samples}))
    pos = np.full((len(frames), len(names), 3), np.nan)
    fidx = {f: i for i, f in enumerate(frames)}
    nidx = {n: j for j, n in enumerate(names)}
    for (f, n), xyz in samples.items():
        pos[fidx[f], nidx[n]] = xyz
    t = np.array([times.get(int(f), np.nan) for f in frames]) if times else None
    data = MarkerData(names, frames, t, pos * scale, None, units, src)
    return fill_gaps(data.select(points), max_gap)


def read_motion(path: str | Path, units: str | None = None, max_gap: int = MAX_GAP, points: list[str] | None = None) -> MarkerData:
    """TRC or long CSV, chosen by extension (``.trc``, ``.csv``) or, failing that, by the first line."""
    path = Path(path)
    if not path.exists():
        raise SoftlabError(f"no such file: {path}", Location(str(path)))
    ext = path.suffix.lower()
    if ext != ".csv" and ext != ".trc":
        with path.open("rb") as fh:
            first = fh.readline()
        ext = ".trc" if first.startswith(b"PathFileType") else ".csv"
    if ext == ".trc":
        if units is not None:
            raise SoftlabError("--units is for CSV files: a TRC file states its own units", Location(str(path)))
        return read_trc(path, max_gap, points)
    return read_csv(path, units or "m", max_gap, points)


def write_trc(path: str | Path, names: list[str], positions_m: np.ndarray, rate: float = 100.0, units: str = "mm") -> None:
    """Write trajectories (n_frames, n_points, 3, metres) as a TRC file (for tests and simulated closures)."""
    scale = 1.0 / UNITS[units]
    n_frames, n_points, _ = positions_m.shape
    out = [
        f"PathFileType\t4\t(X/Y/Z)\t{Path(path).name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
        f"{rate:g}\t{rate:g}\t{n_frames}\t{n_points}\t{units}\t{rate:g}\t1\t{n_frames}",
        "Frame#\tTime\t" + "\t".join(f"{n}\t\t" for n in names).rstrip("\t"),
        "\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(n_points)),
        "",
    ]
    for k in range(n_frames):
        vals = ["" if not np.isfinite(v) else f"{v * scale:.5f}" for v in positions_m[k].reshape(-1)]
        out.append(f"{k + 1}\t{k / rate:.5f}\t" + "\t".join(vals))
    Path(path).write_text("\n".join(out) + "\n", encoding="utf-8")

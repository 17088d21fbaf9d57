"""The ch. 4 sim trials run as they did before the method was restructured (devices only, a trial object).

``reference_ch4.json`` was written by ``python -m tests.ch4.reference --write``
on the code before the restructure: every trial's outcome, metrics and a
SHA-256 of each recorded stream's float64 bytes, read back from the store.

Why the bit-for-bit check is conditional: a trial is pure-Python float
arithmetic (world, controller, guards, method) except a few numpy calls that
go through BLAS (the virtual operator's 3x3 impedance matrices, its placement
check's rotation products and norms), numpy's random streams and libm. BLAS
picks its kernels by the CPU's features (FMA, AVX-512), and the simulation is
chaotic: one ulp in the operator's stiffness moves a trial's length by tens
of cycles and its detachment angles by a factor of several (measured). So
the digests are compared bit for bit where the platform is the reference's
(:func:`tests.ch4.reference.platform_key`: CPU architecture and features,
Python, libc, numpy and its BLAS); anywhere else only what a different
rounding cannot change is checked: every trial ends placed, without faults,
with its streams recorded at 100 Hz and the box moved along the task.
"""

from __future__ import annotations

import json

import pytest

from tests.ch4 import reference as ref

PINNED = json.loads(ref.PINNED.read_text())


@pytest.fixture(scope="module", params=["reference", "fast"])
def rows(request, tmp_path_factory):
    """The SUBSET's trials with the pure-Python kernels and with the compiled ones (SOFTLAB_CH4_KERNEL)."""
    import os

    from softlab_plugins.methods.cooperative_grasp import fast_kernel as fk

    if request.param == "fast" and not os.environ.get("CI"):
        from softlab.errors import SoftlabError

        try:
            fk.load(), fk.load_smoother()
        except SoftlabError as exc:  # no compiler here: under CI the run below fails instead
            pytest.skip(f"the compiled ch. 4 kernels cannot be built here: {exc.message}")
    tmp = tmp_path_factory.mktemp(f"ch4ref-{request.param}")
    old = os.environ.get(fk.ENV)
    os.environ[fk.ENV] = request.param
    try:
        out = []
        for label, name, edits in ref.SUBSET:
            out.extend(ref.run_case(tmp, label, name, edits))
    finally:
        if old is None:
            os.environ.pop(fk.ENV, None)
        else:
            os.environ[fk.ENV] = old
    return out


def _pinned(row: dict) -> dict:
    (p,) = [p for p in PINNED["trials"] if (p["case"], p["index"], p["attempt"]) ==
            (row["case"], row["index"], row["attempt"])]
    return p


def test_the_reduced_runs_are_the_first_trials_of_the_reference(rows):
    assert [(r["case"], r["index"]) for r in rows] == [
        ("characterization", 0), ("characterization", 1), ("pick_and_place", 0), ("pick_and_place", 1)]


def test_every_trial_is_placed_without_faults_and_recorded(rows):
    for r in rows:
        p = _pinned(r)
        assert r["status"] == "done" and r["outcome"] == "placed" == p["outcome"], r["outcome"]
        assert r["metrics"]["faults"] == 0.0
        n = {s: d["rows"] for s, d in r["streams"].items()}
        assert set(n) == set(ref.STREAMS) and len(set(n.values())) == 1, n
        # 100 Hz for as long as the trial lasted (its completion time is a part of it)
        assert n["plate"] >= 100 * r["metrics"]["completion_time"], (n, r["metrics"]["completion_time"])
        assert r["metrics"]["min_corners_in_contact"] >= 1.0


def test_the_box_went_where_the_task_says(rows):
    for r in rows:
        m = r["metrics"]
        if r["case"] == "characterization":  # task x: 50 cm along x, y and z kept
            assert 0.4 < m["diff_x"] < 0.6 and m["diff_y"] < 0.1 and m["diff_z"] < 0.1, m
        else:  # 47 cm right, 27 cm down
            assert 0.35 < m["diff_x"] < 0.6 and 0.18 < m["diff_y"] < 0.36, m
        assert m["placement_error"] < 0.05, m


@pytest.mark.skipif(ref.platform_key() != PINNED["platform"],
                    reason="not the reference platform: BLAS and libm may round differently (see the module docstring)")
def test_bit_for_bit_on_the_reference_platform(rows):
    for r in rows:
        p = _pinned(r)
        assert r["streams"] == p["streams"], (r["case"], r["index"])
        assert r["metrics"] == p["metrics"], (r["case"], r["index"])

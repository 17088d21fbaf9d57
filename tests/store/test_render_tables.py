"""`softlab show` renders a method's tables as aligned text, not JSON."""

from softlab.cli.results import render_tables


def test_records_become_an_aligned_table_with_summaries_and_vectors():
    lines = render_tables({
        "reading": "closer to 0 is smoother",
        "characterization": [
            {"task": "x", "t": {"mean": 21.97, "std": 0.618, "n": 5}, "diff": [0.5017, None, 0.00282]},
            {"task": "yy", "t": {"mean": 2.5, "std": None}, "diff": [1, 2, 3]},
        ],
    })
    assert lines[0] == "  reading: closer to 0 is smoother"
    header, row1, row2 = lines[-3:]
    assert header.split() == ["task", "t", "diff"]
    assert "21.97 ± 0.618" in row1 and "0.5017 / - / 0.00282" in row1
    assert row2.split()[0] == "yy" and "2.5" in row2 and "±" not in row2
    # columns line up: every row starts its second column where the header does
    col = header.index("t ")
    assert row1[col - 1] == " " and row1[col] != " " and row2[col] != " "


def test_nested_groups_and_scalars():
    lines = render_tables({"pick": {"paired": [{"metric": "t", "p": 0.0123456}]}, "n": 10})
    assert "  pick" in lines and any("0.01235" in line for line in lines)
    assert lines[-1] == "  n: 10"


def test_rows_keyed_by_name_become_a_table():
    lines = render_tables({"table_4_1": {"sp": {"t": 22.27, "f": 7.2}, "ep": {"t": 22.94, "f": 7.8}}})
    header, sp, ep = lines[-3:]
    assert header.split() == ["t", "f"]
    assert sp.split() == ["sp", "22.27", "7.2"] and ep.split() == ["ep", "22.94", "7.8"]


def _summary(method, cells=("speed=slow", "speed=fast"), metrics=("duration", "sparc_x", "sparc_y", "sparc_z")):
    rows = [{"phase": "main", "cell": c, "metric": m, "n": 5, "mean": 1.0 + i + j / 10, "std": 0.5, "min": 0.0,
             "max": 9.0} for i, c in enumerate(cells) for j, m in enumerate(metrics)]
    return {"run": {"id": "r1", "protocol_name": "demo", "status": "done", "reason": None, "backend": "sim",
                    "seed": 0, "started": "t0", "ended": "t1", "n_trials": 10},
            "counts": {"final": 10, "attempts": 10, "cutoff": 0, "by_status": {"done": 10}},
            "success": [], "metrics": rows, "limit_hits": 0, "control_loops": {}, "questionnaires": [],
            "method": method}


def test_show_with_method_tables_puts_the_metric_list_behind_all():
    from softlab.cli.results import render

    s = _summary({"table": [{"speed": "slow", "t": {"mean": 1.0, "std": 0.5}}]})
    text = render(s)
    assert "n=5" not in text  # no per-metric lines by default
    assert "metrics: 4 per trial in 2 cells; the method's tables below group the ones it reports" in text
    assert "`--all` lists every one" in text
    full = render(s, all_metrics=True)
    assert sum("n=5" in line for line in full.splitlines()) == 8
    assert "method tables" in full


def test_show_without_method_tables_gives_one_column_per_metric():
    from softlab.cli.results import render

    text = render(_summary({"mean_draw": 0.5}))  # a scalar is no table
    lines = text.splitlines()
    head = next(i for i, line in enumerate(lines) if line.startswith("metrics (mean"))
    header, slow, fast = lines[head + 1: head + 4]
    assert header.split() == ["duration", "sparc_x", "sparc_y", "sparc_z"]
    assert slow.split() == ["speed=slow", "1", "1.1", "1.2", "1.3"]
    assert fast.split() == ["speed=fast", "2", "2.1", "2.2", "2.3"]
    assert "n=5" not in text


def test_metric_matrix_cuts_columns_at_the_width_and_keeps_families_whole():
    from softlab.cli.results import metric_matrix

    names = ["completion_time", "detach_x_deg", "detach_y_deg", "sparc_x", "sparc_y", "sparc_z",
             "std_x", "std_y", "std_z"]
    rows = [{"phase": "p", "cell": c, "metric": m, "mean": 0.001234 * (k + 1), "n": 3}
            for c in ("controller=sp,task=x", "controller=ep,task=x") for k, m in enumerate(names)]
    lines = metric_matrix(rows, width=70)
    assert all(len(line) <= 70 for line in lines)
    headers = [line.split() for line in lines if line.startswith("   ")]  # header lines: no row label
    assert [n for h in headers for n in h] == names  # every metric once, in family order
    for fam in ("sparc", "std"):
        assert sum(any(n.startswith(fam + "_") for n in h) for h in headers) == 1, headers

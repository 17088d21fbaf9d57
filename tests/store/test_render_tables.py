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

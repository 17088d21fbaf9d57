"""`softlab show RUN` lists the metrics compactly; `--all` lists every metric of every cell."""

import pytest

from softlab.cli.app import main


from cli_run import cli


def test_show_all_lists_every_metric_line(pm, write_protocol, tmp_path, capsys):
    store = tmp_path / "s.sqlite"
    code, out, err = cli(capsys, "run", write_protocol(), "--store", store, "--headless")
    assert code == 0, err
    run_id = out.strip()
    code, short, _ = cli(capsys, "show", run_id, "--store", store)
    assert code == 0
    code, full, _ = cli(capsys, "show", run_id, "--store", store, "--all")
    assert code == 0
    per_metric = [line for line in full.splitlines() if " n=" in line]
    assert len(per_metric) >= 4 and all("±" in line for line in per_metric)
    assert not any(" n=" in line for line in short.splitlines())
    assert "`--all` adds sd and n" in short or "`--all` lists every one" in short
    assert len(short.splitlines()) < len(full.splitlines())

"""`softlab monitor`: the app fed from the store alone (written by the real store writer), read-only."""

from datetime import datetime

import pytest

from conftest import screen_text
from fakes import BLINDED_LEVELS, FakeHandle
from softlab.tui.app import SoftlabApp
from softlab.tui.sources import StoreSource

store_writer = pytest.importorskip("softlab.store.writer")


def store_rows(path, run_id):
    from softlab.store.read import read_store

    with read_store(path) as r:
        return r.trial_rows(run_id)


def record(path, upto=None, finish=True):
    """Run the fake engine with the store writer on its bus, as the engine does; return (handle, store)."""
    store = store_writer.Store(path)
    h = FakeHandle()
    h.bus.subscribe(store.write)
    h.run_start()
    n = len(h.schedule) if upto is None else upto
    for i in range(n):
        h.trial(i, success=(i % 2 == 0))
    if finish:
        h.run_stop("done")
    store.flush()
    return h, store


async def test_monitor_shows_a_finished_run_from_the_store(tmp_path):
    path = tmp_path / "s.sqlite"
    h, store = record(path)
    store.close()
    app = SoftlabApp(StoreSource(h.run_id, path), participant_view=False)
    async with app.run_test(size=(80, 24)) as pilot:
        app.refresh_model()
        await pilot.pause()
        text = screen_text(app)
        assert "pick_place_demo · DONE" in text
        assert "trial 8 of 8" in text
        rows = {(r.phase, r.label): r for r in app.model.cell_rows()}
        # even indices succeed: training/extended_patch holds trials 0 and 4
        assert (rows[("training", "extended_patch [K7]")].successes, rows[("training", "extended_patch [K7]")].trials) == (2, 2)
        assert (rows[("training", "single_patch [Q2]")].successes, rows[("training", "single_patch [Q2]")].trials) == (0, 2)
        plot = app.run_screen.query_one("#plot-ft")
        last = plot.rows[-1]  # the last trial's samples, read back: the legend gives the latest values
        assert f"ft ■ fx {last[1]:.3g} N  ■ fy {last[2]:.3g} N  ■ fz {last[3]:.3g} N  plate force (N)" in text
        assert plot.columns == ["t", "fx", "fy", "fz"]
        assert plot.rows[0, 0] >= 14.0  # trial 7 runs from 14 s to 16 s of run clock
        # read-only: no control keys on screen, and pressing them reaches nothing
        assert "p pause" not in text and "E-STOP  !" not in text and "read-only: no engine link" in text
        assert "b view" in text and "q quit" in text
        await pilot.press("p", "s", "exclamation_mark", "n")
        await pilot.pause()
        assert app.sent == []
        await pilot.press("q")
    assert app.return_code == 0


async def test_monitor_follows_a_running_run_by_polling(tmp_path):
    path = tmp_path / "s.sqlite"
    h, store = record(path, upto=2, finish=False)
    h.publish("trial-start", index=2, attempt=0, spec=h.schedule[2].to_dict())
    h.publish("state", index=2, state="contact")
    h.event("note", "second plate loose")
    store.flush()
    app = SoftlabApp(StoreSource(h.run_id, path), participant_view=False)
    async with app.run_test(size=(80, 24)) as pilot:
        app.refresh_model()
        await pilot.pause()
        text = screen_text(app)
        assert "trial 3 of 8" in text and "state contact" in text and "second plate loose" in text
        # the ETA paces on wall time, from the store's timestamps: since trial 0 started, per finished trial
        first = min(r["wall_start"] for r in store_rows(path, h.run_id))
        assert app.model.wall_first == datetime.fromisoformat(first).timestamp()
        m = app.model
        assert m.eta() == pytest.approx((m.wall_last - m.wall_first) / 2 * 6)
        h.publish("state", index=2, state="lift")
        h.publish("trial-stop", index=2, attempt=0, status="done", success=True, outcome="held", metrics={},
                  notes="", data={})
        h.trial(3)
        store.flush()
        app.refresh_model()
        await pilot.pause()
        text = screen_text(app)
        assert "trial 4 of 8" in text or "trial 5 of 8" in text
        assert app.model.finished == 4
        h.run_stop("stopped")
        store.close()
        app.refresh_model()
        await pilot.pause()
        assert "STOPPED" in screen_text(app)


async def test_monitor_participant_view_of_a_blinded_run(tmp_path):
    path = tmp_path / "s.sqlite"
    h, store = record(path, upto=3, finish=False)
    store.close()
    app = SoftlabApp(StoreSource(h.run_id, path), participant_view=True)
    async with app.run_test(size=(80, 24)) as pilot:
        app.refresh_model()
        await pilot.pause()
        text = screen_text(app)
        assert "Participant P01" in text
        for level in BLINDED_LEVELS:
            assert level not in text


def test_cli_monitor_bad_input_exits_2_with_a_message(tmp_path, capsys):
    from softlab.cli.app import main

    with pytest.raises(SystemExit) as exc:
        main(["monitor", "run-x", "--store", str(tmp_path / "missing.sqlite")])
    assert exc.value.code == 2
    assert "no store at" in capsys.readouterr().err  # the same line as every read command's
    path = tmp_path / "s.sqlite"
    _, store = record(path, upto=1)
    store.close()
    with pytest.raises(SystemExit) as exc:
        main(["monitor", "run-9999", "--store", str(path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "no run 'run-9999'" in err and "Traceback" not in err
    with pytest.raises(SystemExit) as exc:
        main(["monitor", "run-0001", "--store", str(path), "--view", "particpant"])
    assert exc.value.code == 2
    assert "did you mean 'participant'" in capsys.readouterr().err


def test_finished_run_elapsed_time_comes_from_the_store_not_the_machine_clock(tmp_path):
    """The monitor of a finished run: wall time from the first trial's start to the run's end, as stored."""
    from softlab.tui.model import RunModel

    path = tmp_path / "s.sqlite"
    h, store = record(path)
    store.close()
    src = StoreSource(h.run_id, path)
    model = RunModel(wall=lambda: 4_000_000_000.0)  # a machine clock far in the future must not show
    src.prime(model)
    model.apply_all(src.drain())
    first = min(r["wall_start"] for r in store_rows(path, h.run_id))
    assert model.wall_first == datetime.fromisoformat(first).timestamp()
    assert model.wall_last == datetime.fromisoformat(src.run["ended"]).timestamp()
    assert model.eta() == 0.0
    src.close()

"""The monitor's model keeps a run's lazy schedule as it is and takes planned counts per cell from it."""

from softlab.protocol.schedule import expand
from softlab.protocol.schema import Protocol
from softlab.protocol.trials import TrialDicts
from softlab.tui.model import RunModel


def _protocol(participants: int) -> Protocol:
    return Protocol.model_validate({
        "format": 1, "name": "big", "rig": {"devices": {}}, "method": {"plugin": "m"},
        "variables": {"grp": {"levels": ["g", "h"], "between": True}, "m": {"levels": ["EP", "SP"]},
                      "size": {"levels": ["a", "b", "c", "d"]}},
        "participants": {"count": participants},
        "phases": [{"name": "train", "repetitions": 1, "gate": {"until": "successes_in_row", "k": 2, "max_trials": 9}},
                   {"name": "test", "cross": ["m", "size"], "repetitions": 30, "order": "random"}],
        "blinding": {"variables": ["m"]},
    })


def _start(schedule) -> RunModel:
    model = RunModel()
    model.apply({"type": "run-start", "run": "r", "t": 0.0, "protocol_name": "big", "schedule": schedule})
    return model


def _rows(model):
    return [(r.phase, r.label, r.planned) for r in model.cell_rows()]


def test_lazy_schedule_is_kept_and_counted_like_the_list():
    s = expand(_protocol(40))
    view = s.trials.dicts()
    lazy = _start(view)
    listed = _start([t.to_dict() for t in s.trials])  # what every spec as a dict gave
    assert isinstance(lazy.schedule, TrialDicts) and lazy.schedule.trials is s.trials
    assert lazy.total == listed.total == len(s.trials)
    assert _rows(lazy) == _rows(listed)
    assert sum(p for _, _, p in _rows(lazy)) == s.counts()["required"]
    assert lazy.blinded == listed.blinded == {"m"} and lazy.blinded_levels == listed.blinded_levels == {"EP", "SP"}
    last = len(s.trials) - 1
    lazy.apply({"type": "trial-start", "run": "r", "t": 1.0, "index": last, "attempt": 0})
    assert (lazy.participant, lazy.levels) == (s.trials[last].participant, s.trials[last].levels)


def test_a_million_trial_run_starts_a_model_without_listing_it():
    import tracemalloc

    s = expand(_protocol(4000))  # 4000 x (9 + 240) = 996 000 trials
    tracemalloc.start()
    try:
        model = _start(s.trials.dicts())
        size, _ = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert model.total == 996_000
    assert size < 5 * 2**20  # a list of that many dicts would be about a gigabyte

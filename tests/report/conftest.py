"""Small runs of the built-in protocols in one store for the report tests (built once per session: about 10 s).

ch. 1 (RBO Hand 2 closures, 2 trials), ch. 4 (characterization reduced to task x at 10 cm, one trial per
controller), ch. 5 Exp. 1 (4 participants; once done, once stopped by the operator after 2 trials) and
Exp. 2 (3 participants, with the questionnaire).
"""

from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]


def _run(store, name, text=None, stop_after=None, **overrides):
    from softlab.cli.power import apply_overrides
    from softlab.engine.runner import start_run
    from softlab.protocol.loader import load_protocol

    path = ROOT / "protocols" / name
    data = apply_overrides(yaml.safe_load(text or path.read_text()), overrides)
    box, closed = {}, []

    def observer(doc):
        if stop_after and doc["type"] == "trial-stop" and doc.get("final"):
            closed.append(doc["index"])
            if len(closed) == stop_after:
                box["h"].stop()

    handle = start_run(load_protocol(path, text=yaml.safe_dump(data, sort_keys=False)), store=store,
                       observers=[observer])
    box["h"] = handle
    status = handle.wait(120)
    assert status == ("stopped" if stop_after else "done"), (name, status, handle.reason)
    return handle.run_id


@pytest.fixture(scope="session")
def runs(tmp_path_factory):
    """(store path, {label: run id})."""
    store = tmp_path_factory.mktemp("report-store") / "s.sqlite"
    ch4 = (ROOT / "protocols" / "ch4_characterization.yaml").read_text()
    ch4 = ch4.replace("rig: ch4_sawyer_ft", f"rig: {ROOT / 'devices' / 'rigs' / 'ch4_sawyer_ft.yaml'}")
    ch4 = ch4.replace("levels: [x, y, z]", "levels: [x]").replace("repetitions: 5", "repetitions: 1")
    ch4 = ch4.replace("    timeout_s: 90", "    timeout_s: 60\n    tasks: {x: {displacement: [0.1, 0.0, 0.0]}}")
    ids = {
        "ch1": _run(store, "ch1_closures_rbo_hand2.yaml"),
        "ch4": _run(store, "ch4_characterization.yaml", text=ch4),
        "ch5_exp1": _run(store, "ch5_exp1_workspace.yaml", **{"participants.count": 4}),
        "ch5_stopped": _run(store, "ch5_exp1_workspace.yaml", stop_after=2, **{"participants.count": 4}),
        "ch5_exp2": _run(store, "ch5_exp2_precision.yaml", **{"participants.count": 3}),
    }
    return store, ids

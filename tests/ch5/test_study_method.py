"""The fingerpen_study method and the touchscreen sensor driven by a fake TrialContext (no engine)."""

import numpy as np
import pytest

from softlab.api import TrialSpec
from softlab_plugins.methods.fingerpen.method import FingerPenStudy
from softlab_plugins.methods.fingerpen.writer import WriterModel, simulate_trial, writer_params
from softlab_plugins.sensors.touchscreen.plugin import Touchscreen
from test_study_fakes import FakeContext, make_participant, make_trial


@pytest.fixture
def screen():
    return Touchscreen.build(Touchscreen.Options(), "sim", None, "screen")


def run(trial, participant, screen):
    ctx = FakeContext(trial, participant, {"screen": screen})
    return FingerPenStudy().run_trial(ctx), ctx


def test_trace_trial_records_touches_at_about_50_hz(screen):
    """Thesis §5.4: touch points at ~50 Hz; the stream carries t, x, y, stroke, pointer (CSS px, s)."""
    r, ctx = run(make_trial("triangle"), make_participant(), screen)
    assert r.success and r.outcome == "traced"
    touch = ctx.stream("touch")
    assert set(touch) == {"t", "x", "y", "stroke", "pointer"}
    rate = 1.0 / np.median(np.diff(touch["t"]))
    assert 45 < rate < 55
    assert set(r.metrics) >= {"mean_err", "max_err", "std_err", "time"}
    assert r.metrics["max_err"] >= r.metrics["mean_err"] > 0
    assert r.metrics["time"] == pytest.approx(touch["t"][-1] - touch["t"][0])
    # the touches are in the lower (displaced) part of the canvas; the metrics removed the offset
    assert touch["y"].min() > 380
    assert r.data["screen"]["device_pixel_ratio"] == 3.0


def test_word_trial_metrics_and_strokes(screen):
    r, ctx = run(make_trial("ciao"), make_participant(), screen)
    touch = ctx.stream("touch")
    assert r.outcome == "written"
    assert sorted(set(touch["stroke"].astype(int))) == [0, 1, 2, 3, 4]  # C, I, A, A's bar, O
    assert r.metrics["width"] == pytest.approx(touch["x"].max() - touch["x"].min())
    assert r.metrics["height"] == pytest.approx(touch["y"].max() - touch["y"].min())


def test_same_seeds_same_trace_and_matches_pure_simulation(screen):
    """A participant's writing is a pure function of their seed, practice and the trial's seed:
    the device path (method + touchscreen) and the pure path (simulate_trial) agree exactly."""
    p = make_participant(seed=42)
    r1, _ = run(make_trial("ellipse", seed=9), p, screen)
    r2, _ = run(make_trial("ellipse", seed=9), p, screen)
    assert r1.metrics == r2.metrics
    pure = simulate_trial(WriterModel(), 42, "fingerpen", "ellipse", trial_seed=9)
    for k in ("mean_err", "max_err", "std_err", "time"):
        assert r1.metrics[k] == pytest.approx(pure[k], rel=1e-12)
    r3, _ = run(make_trial("ellipse", seed=10), p, screen)
    assert r3.metrics != r1.metrics


def test_practice_reduces_noise_of_an_unfamiliar_posture():
    """ParticipantState.completed drives learning: noise multiplier 1 + u·exp(−n/τ)."""
    model = WriterModel.model_validate({"postures": {"fingerpen": {"unfamiliar": 0.5}}})
    p0 = writer_params(model, 5, "fingerpen", 0)
    p9 = writer_params(model, 5, "fingerpen", 9)
    ff = writer_params(model, 5, "freefinger", 9)
    assert p9.noise < p0.noise
    assert writer_params(model, 5, "freefinger", 0).noise == ff.noise  # no practice effect without `unfamiliar`
    done = tuple(TrialSpec(index=i, phase="training", participant="P01", levels={"posture": "fingerpen"},
                           codes={}, seed=i) for i in range(9))
    from softlab_plugins.methods.fingerpen.writer import model_of

    st = make_participant(seed=5, model={"postures": {"fingerpen": {"unfamiliar": 0.5}}}, completed=done)
    assert st.practice(posture="fingerpen") == 9
    assert model_of(st).postures["fingerpen"].unfamiliar == 0.5


def test_participants_differ_and_null_postures_are_exchangeable():
    """Different seeds give different writers; with the null model a participant's two postures
    draw from the same distribution (the multipliers are equal, only the individual factor differs)."""
    m = WriterModel()
    speeds = [writer_params(m, s, "fingerpen").speed for s in range(200)]
    assert np.std(np.log(speeds)) == pytest.approx(np.hypot(m.speed_sd, m.posture_sd), rel=0.2)
    ratio = [np.log(writer_params(m, s, "fingerpen").speed / writer_params(m, s, "freefinger").speed)
             for s in range(400)]
    assert abs(np.mean(ratio)) < 3 * np.std(ratio) / np.sqrt(len(ratio))


def test_questionnaire_answers_are_valid_and_seeded():
    from softlab.protocol.schema import Questionnaire
    from softlab_plugins.methods.fingerpen.questionnaire import C_ITEMS, FP_ITEMS, summarize_answers

    q = Questionnaire.model_validate({"name": "ux", "items": FP_ITEMS + C_ITEMS})
    m = FingerPenStudy()
    answers = [m.answer_questionnaire(q, make_participant(f"P{i:02d}", seed=i)) for i in range(40)]
    assert answers[3] == m.answer_questionnaire(q, make_participant("P03", seed=3))
    for a in answers:
        for it in q.items:
            if it.type == "categorical":
                assert a[it.id] in it.choices
            else:
                assert 1 <= a[it.id] <= 5 and isinstance(a[it.id], int)
    summary = summarize_answers(answers, q.items)
    for iid, pct in summary.items():
        assert sum(pct.values()) == pytest.approx(100.0)
    # null writer: the comparison items are not systematically one-sided
    c1 = [a["C1"] for a in answers]
    assert 2.0 < np.mean(c1) < 4.0


def test_the_real_backend_is_the_capture_page():
    # the browser capture page (tests/ch5_capture/); before it, --backend real was refused here
    dev = Touchscreen.build(Touchscreen.Options(port=0, announce=False, screen_width_mm=71.5), "real", None, "screen")
    try:
        assert dev.url.startswith("http://127.0.0.1:") and dev.operator_paced and dev.poll() == []
    finally:
        dev.close()


def test_trial_without_final_lift_is_reported_not_hidden(screen):
    """A trace that does not end within timeout_s keeps its touches and says so (success False)."""
    m = FingerPenStudy(FingerPenStudy.Options(timeout_s=1.0))
    ctx = FakeContext(make_trial("boat"), make_participant(), {"screen": screen})
    r = m.run_trial(ctx)
    assert r.success is False and r.outcome == "timeout" and "no final lift" in r.notes
    assert len(ctx.stream("touch")["t"]) > 0 and r.metrics["samples"] > 0


def test_metric_plugins_evaluate_recorded_streams(screen):
    """The registered metric plugins compute the same numbers from the streams as the method."""
    from softlab.api import TrialResult
    from softlab.plugins import PluginManager

    pm = PluginManager()
    names = pm.registry("metric").names()
    assert {"text_bbox", "tracing_error", "completion_time"} <= set(names)
    r, ctx = run(make_trial("ellipse"), make_participant(), screen)
    streams = {"touch": ctx.stream("touch")}
    m = pm.get("metric", "tracing_error").cls().evaluate(TrialResult(data=r.data), streams, ctx.trial)
    assert m == {k: r.metrics[k] for k in ("mean_err", "max_err", "std_err")}
    t = pm.get("metric", "completion_time").cls().evaluate(TrialResult(data=r.data), streams, ctx.trial)
    assert t["time"] == pytest.approx(r.metrics["time"])


def test_manipulability_gains_follow_the_hand_model():
    """Opt-in writer defaults from the hand model's writing-plane ellipses (Eqs. 5.4, 5.5): ray
    ratios along the screen's axes, by hand from writing_plane_ellipse, raised to the exponent."""
    pytest.importorskip("softlab_plugins.hands.human_hand.manipulability")
    from softlab_plugins.hands.human_hand.manipulability import writing_plane_ellipse
    from softlab_plugins.methods.fingerpen.writer import manipulability_gains

    def ray(e, u):
        (a, b), (d1, d2) = e["semi_axes"], e["directions"]
        return 1 / np.sqrt(np.dot(u, d1) ** 2 / a**2 + np.dot(u, d2) ** 2 / b**2)

    fp, ff = writing_plane_ellipse("fingerpen"), writing_plane_ellipse("freefinger")
    gx, gy, gv = manipulability_gains("fingerpen", exponent=1.0)
    assert gx == pytest.approx(ray(fp, (1, 0)) / ray(ff, (1, 0)))
    assert gy == pytest.approx(ray(fp, (0, 1)) / ray(ff, (0, 1)))
    assert gv == pytest.approx(np.sqrt(fp["area"] / ff["area"]))
    assert manipulability_gains("fingerpen", exponent=0.0) == (1.0, 1.0, 1.0)
    g01 = manipulability_gains("fingerpen", exponent=0.1)
    assert g01[0] == pytest.approx(gx**0.1)
    m = WriterModel.model_validate({"postures": {"fingerpen": {"from_manipulability": "section"}}})
    base = writer_params(WriterModel(), 3, "fingerpen")
    with_m = writer_params(m, 3, "fingerpen")
    assert with_m.size_x == pytest.approx(base.size_x * g01[0])
    assert with_m.speed == pytest.approx(base.speed * g01[2])
    with pytest.raises(ValueError, match="hand model knows"):
        WriterModel.model_validate({"postures": {"pen": {"from_manipulability": "section"}}})

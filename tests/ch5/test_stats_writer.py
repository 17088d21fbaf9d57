"""The analysis tested on itself with the virtual writer: size under the null, power under an effect.

Each simulated study is Experiment 1 (thesis §5.4.1): 25 participants write "CIAO" once per posture;
the full paired procedure of softlab.analysis.stats (Shapiro–Wilk + extreme-outlier check, then
paired t or signed-rank) compares the postures.
"""

import numpy as np
import pandas as pd
import pytest

from softlab.analysis import stats as S
from softlab_plugins.methods.fingerpen.writer import WriterModel, simulate_trial


def study_frame(model, study, n=25, metric="height", figure="ciao", instances=1):
    rows = []
    for i in range(n):
        pseed = 1_000_003 * study + i
        for k, posture in enumerate(("fingerpen", "freefinger")):
            for rep in range(instances):
                m = simulate_trial(model, pseed, posture, figure, trial_seed=pseed * 31 + 2 * rep + k)
                rows.append({"participant": f"P{i + 1:02d}", "phase": "workspace", "level.posture": posture,
                             "status": "done", "final": True, "cutoff": False, f"m.{metric}": m[metric]})
    return pd.DataFrame(rows)


def study_arrays(model, study, n=25, metric="height", figure="ciao"):
    """Per-participant (FreeFinger, FingerPen) values without building a table (one instance each)."""
    ff, fp = np.empty(n), np.empty(n)
    for i in range(n):
        pseed = 1_000_003 * study + i
        fp[i] = simulate_trial(model, pseed, "fingerpen", figure, trial_seed=pseed * 31)[metric]
        ff[i] = simulate_trial(model, pseed, "freefinger", figure, trial_seed=pseed * 31 + 1)[metric]
    return ff, fp


def p_value(df, metric="height", force=None):
    if force:
        a, b = S.paired_table(df, f"m.{metric}", "participant", "level.posture", "freefinger", "fingerpen")
        return S.paired_comparison(a.to_numpy(), b.to_numpy(), force=force).p
    (row,) = S.compare_trials(df, metric, within="posture", levels=["fingerpen", "freefinger"])
    return row["p"]


def test_null_writer_rejects_at_the_nominal_rate():
    """Null writer (equal parameters for both postures): over 160 studies the procedure rejects at
    p < 0.05 in about 5 % of them (inside the 99.9 % Clopper–Pearson interval of the count)."""
    model = WriterModel()
    reps = 160
    k = sum(p_value(study_frame(model, s)) < 0.05 for s in range(reps))
    lo, hi = S.binomial_interval(k, reps, 0.999)
    assert lo <= 0.05 <= hi, (k, reps)


def test_injected_effect_found_at_the_predicted_power():
    """A 5 % smaller height with FingerPen: its true d_z is measured on 600 virtual participants;
    over 120 studies of 25 the paired t-test rejects at the rate the noncentral-t power of that d_z
    predicts (tolerance: 3 combined standard errors of the rate and of the prediction).

    The noncentral-t power holds for normal differences: the participants' common size factor
    (size_sd) is switched off here, since a log-normal scale shared by both postures makes the
    differences a scale mixture (heavy-tailed), for which the t-test's power exceeds the formula's
    (seen at 0.35 against 0.21 with the default spread)."""
    model = WriterModel.model_validate({"size_sd": 0.0, "postures": {"fingerpen": {"size_y": 0.95}}})
    a, b = study_arrays(model, study=10_000, n=600)
    diff = b - a
    dz = S.cohens_dz(diff)
    assert dz < -0.2  # the effect is there and in the injected direction
    predicted = S.power_paired_t(dz, 25)
    # uncertainty of the prediction from the d_z estimate: SE(d_z) ≈ sqrt((1 + d²/2)/n)
    se_d = np.sqrt((1 + dz**2 / 2) / diff.size)
    slope = (S.power_paired_t(dz - 0.01, 25) - S.power_paired_t(dz + 0.01, 25)) / 0.02
    reps = 120
    k = 0
    for s in range(reps):
        ff, fp = study_arrays(model, s)
        k += S.paired_comparison(ff, fp, force="t").p < 0.05
    rate = k / reps
    se = np.sqrt(predicted * (1 - predicted) / reps + (slope * se_d) ** 2)
    assert abs(rate - predicted) < 3 * se, (rate, predicted, dz)

"""Amendment 14's read-out words (experiments/common/equivalence.py) and its rliable report
(experiments/common/rl_report.py), on hand-made seeds with known answers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as scipy_stats

from experiments.common import equivalence as eq
from experiments.common import rl_report


def test_tost_is_the_larger_one_sided_welch_p_and_sits_inside_the_90_interval():
    rng = np.random.default_rng(0)
    a, b = rng.normal(0.50, 0.02, 20), rng.normal(0.51, 0.02, 20)
    p = eq.tost_p(a, b, 0.05)
    assert p < 0.05  # close arms, small spread: equivalent within 0.05
    d, se = a.mean() - b.mean(), np.sqrt(a.var(ddof=1) / 20 + b.var(ddof=1) / 20)
    dof = se**4 / ((a.var(ddof=1) / 20) ** 2 / 19 + (b.var(ddof=1) / 20) ** 2 / 19)
    hand = max(scipy_stats.t.sf((d + 0.05) / se, dof), scipy_stats.t.cdf((d - 0.05) / se, dof))
    assert p == pytest.approx(hand, rel=1e-9)
    half = scipy_stats.t.ppf(0.95, dof) * se  # the 90 % interval lies inside the margin
    assert -0.05 < d - half and d + half < 0.05
    assert eq.tost_p(a, b + 0.2, 0.05) > 0.5  # far apart: not equivalent


def test_words_follow_the_adjusted_p_values_and_floors_claim_nothing():
    assert eq.words(0.01, 0.5, 0.05) == "different"
    assert eq.words(0.5, 0.01, 0.05) == "equivalent within +-0.05"
    assert eq.words(0.01, 0.01, 0.05) == "different, within +-0.05"
    assert eq.words(0.5, 0.5, 0.05) == "undetermined"
    assert eq.floor_value([0, 0, 0], [0, 0]) == 0.0 and eq.floor_value([1, 1], [1, 1]) == 1.0
    assert eq.floor_value([0, 0], [0, 0.1]) is None and eq.floor_value([0.5, 0.5], [0.5, 0.5]) is None
    assert eq.words(0.0, 0.0, 0.05, floor=0.0) == "no claim: both arms at 0 in every seed"
    assert eq.tost_p([0, 0, 0], [0, 0, 0], 0.05) == 1.0  # no spread to judge from


def test_a_family_is_holm_adjusted_together_and_keeps_its_floors():
    rng = np.random.default_rng(1)
    close = dict(a=rng.normal(0.5, 0.01, 20), b=rng.normal(0.5, 0.01, 20), margin=0.05, welch_p=0.9, goal_rate=True)
    floor = dict(a=np.zeros(20), b=np.zeros(20), margin=0.05, welch_p=1.0, goal_rate=True)
    apart = dict(a=rng.normal(10, 1, 20), b=rng.normal(0, 1, 20), margin=1.0, welch_p=1e-9)
    out = eq.read_family([close, floor, apart])
    assert [r["words"] for r in out] == ["equivalent within +-0.05", "no claim: both arms at 0 in every seed",
                                         "different"]
    assert out[2]["welch_p_holm"] == pytest.approx(3e-9)  # the smallest p times the family's size
    with pytest.raises(ValueError, match="margin must be a positive finite number, got -1"):
        eq.tost_p([0, 1], [0, 1], -1)
    with pytest.raises(ValueError, match="finite"):
        eq.tost_p([0, np.nan], [0, 1], 0.05)


def test_rliable_report_on_known_scores():
    scores = {"good": np.tile(np.linspace(0.8, 1.0, 20)[:, None], (1, 5)),
              "poor": np.tile(np.linspace(0.0, 0.2, 20)[:, None], (1, 5))}
    iqm = rl_report.iqm(scores, reps=500)
    assert iqm["good"][0] == pytest.approx(0.9, abs=0.01) and iqm["good"][1] <= 0.9 <= iqm["good"][2]
    poi = rl_report.probability_of_improvement(scores, "good", ["poor"], reps=500)
    assert poi["poor"][0] == pytest.approx(1.0)
    profiles, _ = rl_report.performance_profiles(scores, [0.5])
    assert profiles["good"][0] == 1.0 and profiles["poor"][0] == 0.0
    assert rl_report.normalised([0.0, 5.0, 10.0], 0.0, 10.0).tolist() == [0.0, 0.5, 1.0]
    with pytest.raises(ValueError, match="cell 'terrain'.*not above the random policy's"):
        rl_report.normalised([1.0], 5.0, 5.0, cell="terrain")


def test_the_rliable_intervals_are_the_same_bytes_on_every_call():
    """rliable 1.2.0 resamples with numpy's global RNG (not the random_state it is given): the
    report seeds it per call. Shown on the library itself, then on ours."""
    from rliable import library as rly
    from rliable import metrics

    rng = np.random.default_rng(3)
    scores = {m: rng.normal(size=(20, 5)) for m in ("a", "b", "c")}

    def library_interval():
        return rly.get_interval_estimates(scores, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=200,
                                          random_state=np.random.RandomState(0))[1]["b"].tobytes()

    assert library_interval() != library_interval()  # the library alone: another interval each call
    first = rl_report.iqm(scores, reps=200)
    np.random.seed(123)  # whatever the global state, the same intervals
    assert rl_report.iqm(scores, reps=200) == first
    assert rl_report.probability_of_improvement(scores, "a", ["b", "c"], reps=200) == \
        rl_report.probability_of_improvement(scores, "a", ["b", "c"], reps=200)
    assert [p.tobytes() for p in rl_report.performance_profiles(scores, [0.0])[1].values()] == \
        [p.tobytes() for p in rl_report.performance_profiles(scores, [0.0])[1].values()]

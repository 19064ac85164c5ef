"""The inference behind the verdict, the ablation, Table 1 and the engines benchmark, against
scipy, published examples and simulation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as sps

from experiments.common.stats import (cluster_bootstrap_rate, equivalence, holm, newcombe_diff, resolvable_difference,
                                      seeds_for_equivalence, welch_diff_ci95)


def _welch_power(delta_over_sd, n, reps=40_000, seed=1):
    """Simulated power of a two-sided 5 % Welch test, n seeds per arm, unit SDs."""
    rng = np.random.default_rng(seed)
    a, b = rng.normal(delta_over_sd, 1.0, (reps, n)), rng.normal(0.0, 1.0, (reps, n))
    return float((sps.ttest_ind(a, b, axis=1, equal_var=False).pvalue < 0.05).mean())


def test_resolvable_difference_is_the_t_quantile_multiplier():
    # equal arms: Welch dof = 2n - 2; (t 0.975 + t 0.80) = 3.107 at 6 seeds per arm, 2.876 at 20
    for n, multiplier in ((6, 3.11), (20, 2.88)):
        dof = 2 * n - 2
        got = resolvable_difference(1.0, dof)
        assert got == pytest.approx(multiplier, abs=0.006)
        assert got == pytest.approx(sps.t.ppf(0.975, dof) + sps.t.ppf(0.80, dof), rel=2e-3)
    assert resolvable_difference(2.0, 10) == pytest.approx(2 * resolvable_difference(1.0, 10))
    assert resolvable_difference(0.0, 10) == 0.0
    assert resolvable_difference(1.0, 1e6) == pytest.approx(1.959964 + 0.841621, abs=1e-4)  # the normal 2.80
    with pytest.raises(ValueError, match="dof=0"):
        resolvable_difference(1.0, 0)


@pytest.mark.parametrize("n", [6, 20])
def test_resolvable_difference_has_its_power_in_simulation(n):
    se = np.sqrt(2.0 / n)
    assert _welch_power(resolvable_difference(se, 2 * n - 2) , n) == pytest.approx(0.80, abs=0.025)
    if n == 6:  # the normal-quantile 2.8 se rule falls short at 6 seeds per arm
        assert _welch_power(2.8 * se, n) < 0.72


def test_welch_p_value_matches_scipy():
    a, b = np.array([1.0, 2.5, 3.0, 7.0]), np.array([0.5, 0.1, 0.9, 1.2, 0.3])
    w = welch_diff_ci95(a, b)
    assert w["p_value"] == pytest.approx(sps.ttest_ind(a, b, equal_var=False).pvalue, rel=1e-10)
    assert w["resolvable"] == pytest.approx(resolvable_difference(w["se"], w["dof"]))
    w90 = welch_diff_ci95(a, b, level=0.90)
    assert w["low"] < w90["low"] < w90["high"] < w["high"]
    assert welch_diff_ci95([0.0, 0.0], [0.0, 0.0])["p_value"] == 1.0
    assert welch_diff_ci95([1.0, 1.0], [0.0, 0.0])["p_value"] == 0.0


def test_holm_against_a_hand_example():
    # sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1: 0.02, 0.03, 0.06, 0.04 -> running max 0.02, 0.03, 0.06, 0.06
    np.testing.assert_allclose(holm([0.01, 0.04, 0.03, 0.005]), [0.03, 0.06, 0.06, 0.02])
    np.testing.assert_allclose(holm([0.5, 0.9]), [1.0, 1.0])  # capped at 1
    np.testing.assert_allclose(holm([0.02]), [0.02])
    with pytest.raises(ValueError, match="nan"):
        holm([0.1, float("nan")])


def test_newcombe_interval_matches_the_published_example():
    # Newcombe (1998), Stat. Med. 17:873, example (a): 56/70 - 48/80, method 10: 0.0524 to 0.3339
    d, low, high = newcombe_diff(56, 70, 48, 80)
    assert d == pytest.approx(0.2) and (low, high) == pytest.approx((0.0524, 0.3339), abs=5e-5)
    d, low, high = newcombe_diff(102, 102, 102, 102, level=0.90)  # two perfect rows: a narrow band around 0
    assert d == 0.0 and -0.03 < low < 0 < high < 0.03


def test_cluster_bootstrap_of_equal_clusters_has_the_closed_form_spread():
    hits, trials = np.array([0, 2, 5, 10, 17, 3]), np.full(6, 17)
    p = hits / trials
    low, high = cluster_bootstrap_rate(hits, trials, n_resamples=40_000)
    # equal clusters: the resampled rate is the mean of resampled per-seed rates, SD sqrt(mean((p - pbar)^2) / S)
    sd = np.sqrt(np.mean((p - p.mean()) ** 2) / p.size)
    assert (high - low) / (2 * 1.96) == pytest.approx(sd, rel=0.08)
    ref = sps.bootstrap((p,), np.mean, n_resamples=40_000, method="percentile", rng=np.random.default_rng(5))
    assert (low, high) == pytest.approx((ref.confidence_interval.low, ref.confidence_interval.high), abs=0.01)
    assert cluster_bootstrap_rate(hits, trials) == cluster_bootstrap_rate(hits, trials)  # deterministic
    pooled = np.array(sps.binomtest(int(hits.sum()), int(trials.sum())).proportion_ci(method="wilson"))
    assert high - low > 2 * (pooled[1] - pooled[0])  # between-seed spread: wider than the pooled-episode interval


def test_cluster_bootstrap_rejects_bad_counts():
    with pytest.raises(ValueError, match=r"hits=\[3, 1\], trials=\[2, 2\]"):
        cluster_bootstrap_rate([3, 1], [2, 2])
    with pytest.raises(ValueError, match=">= 2 seeds"):
        cluster_bootstrap_rate([1], [2])


def test_equivalence_reads_the_intervals():
    assert equivalence(-1.0, 2.0, -1.5, 2.5, margin=3.0) == "equivalent within margin"
    assert equivalence(-1.0, 4.0, -1.5, 4.5, margin=3.0) == "undetermined"
    assert equivalence(1.0, 4.0, 0.5, 4.5, margin=3.0) == "different"
    assert equivalence(0.0, 0.0, 0.0, 0.0, margin=3.0) == "undetermined"  # no spread to judge from
    with pytest.raises(ValueError, match="margin must be > 0, got 0"):
        equivalence(-1.0, 1.0, -1.0, 1.0, margin=0)


def test_seeds_for_equivalence_gives_the_tost_its_power():
    n = seeds_for_equivalence(1.0, 1.0, margin=1.0)
    assert 17 <= n <= 21  # 2 (z 0.95 + z 0.90)^2 = 17.1 with normal quantiles, a little more with t

    def tost_power(n, reps=20_000):
        rng = np.random.default_rng(2)
        a, b = rng.normal(0, 1, (reps, n)), rng.normal(0, 1, (reps, n))
        d, se = a.mean(1) - b.mean(1), np.sqrt(a.var(1, ddof=1) / n + b.var(1, ddof=1) / n)
        return float((np.abs(d) + sps.t.ppf(0.95, 2 * n - 2) * se < 1.0).mean())

    assert tost_power(n) == pytest.approx(0.80, abs=0.03) and tost_power(n - 4) < 0.76

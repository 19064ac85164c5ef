"""The sigma test's read-outs (protocol amendment 13) on hand-made rows: Welch against scipy,
Holm over the family, and the decision rule both ways; its specs are the figures' at four sigmas."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from experiments.common.stats import holm
from experiments.paper.settings import ALGO_PRESETS, run_spec
from experiments.sigma_test import readout
from experiments.sigma_test.__main__ import FULL, main, make_specs


def rows_of(returns: dict, goal=0.0, seeds=5):
    """{(sigma, method): mean return} -> per-seed rows, each seed the mean plus a fixed spread."""
    spread = np.linspace(-1.0, 1.0, seeds)
    return [dict(sigma=sigma, method=m, seed=i, final_return=float(v + spread[i]), goal_fraction=goal)
            for (sigma, m), v in returns.items() for i in range(seeds)]


def flat(htron_gain_at):
    """Reinforce and PPO at 10 everywhere; HTRON at 10 + htron_gain_at[sigma]."""
    out = {}
    for sigma in readout.SIGMAS:
        out[(sigma, "htron")] = 10.0 + htron_gain_at.get(sigma, 0.0)
        out[(sigma, "reinforce")] = out[(sigma, "ppo")] = 10.0
    return out


def test_differences_are_welch_with_holm_over_sixteen_read_outs():
    rows = rows_of(flat({0.02: 3.0}))
    rows[0]["final_return"] += 0.5  # HTRON's first seed at sigma 0.02: unequal spreads
    diffs = readout.differences(rows)
    assert len(diffs) == 16 and {d["family_size"] for d in diffs} == {16}
    d = next(d for d in diffs if d["sigma"] == 0.02 and d["comparison"] == "htron - reinforce" and d["metric"] == "return")
    a = [r["final_return"] for r in rows if r["sigma"] == 0.02 and r["method"] == "htron"]
    b = [r["final_return"] for r in rows if r["sigma"] == 0.02 and r["method"] == "reinforce"]
    ref = stats.ttest_ind(a, b, equal_var=False)
    assert d["diff"] == pytest.approx(np.mean(a) - np.mean(b)) and d["p_value"] == pytest.approx(ref.pvalue)
    np.testing.assert_allclose([x["holm_p"] for x in diffs], holm([x["p_value"] for x in diffs]))


def test_the_hypothesis_is_supported_only_by_a_significant_gain_that_grows_as_sigma_shrinks():
    supported = readout.decision(readout.differences(rows_of(flat({0.02: 5.0}))))
    assert supported["supported"] and supported["smallest_sigma"] == 0.02 and supported["largest_sigma"] == 0.25
    no_gain = readout.decision(readout.differences(rows_of(flat({}))))
    assert not no_gain["supported"] and not no_gain["positive_and_significant"]
    loss = readout.decision(readout.differences(rows_of(flat({0.02: -5.0}))))
    assert not loss["supported"]
    flat_gain = readout.decision(readout.differences(rows_of(flat({s: 5.0 for s in readout.SIGMAS}))))
    assert flat_gain["positive_and_significant"] and not flat_gain["larger_than_at_largest"]
    assert not flat_gain["supported"]  # heavy tails help, but not more at small sigma
    md = readout.markdown(readout.differences(rows_of(flat({0.02: 5.0}))), supported)
    assert "**supported**" in md and "over all 16 read-outs" in md


def test_a_missing_method_is_an_error_naming_it():
    rows = [r for r in rows_of(flat({})) if not (r["method"] == "ppo" and r["sigma"] == 0.1)]
    with pytest.raises(ValueError, match=r"sigma 0.1 has no rows of \['ppo'\]"):
        readout.differences(rows)


def test_specs_are_the_figures_goal_runs_at_the_four_sigmas_with_tuned_learning_rates():
    specs = make_specs(quick=False)
    assert [s.method for s in specs] == list(readout.METHODS)
    for s in specs:
        fig2 = run_spec(s.method, "goal", 0.25, False, "calibrated")
        assert s.sigmas == readout.SIGMAS and s.seeds == FULL["seeds"] and s.num_updates == 120
        assert s.env_overrides == fig2.env_overrides and dict(s.algo_overrides) == ALGO_PRESETS["calibrated"][s.method]


def test_readout_only_rewrites_the_committed_tables_from_the_committed_per_seed_file(tmp_path):
    import os
    import shutil

    committed = os.path.join("results", "sigma")
    shutil.copy(os.path.join(committed, "per_seed.csv"), tmp_path / "per_seed.csv")
    main(["--readout-only", "--out", str(tmp_path)])
    for name in ("differences.csv", "differences.md", "decision.json"):
        with open(os.path.join(committed, name)) as a, open(tmp_path / name) as b:
            assert a.read() == b.read(), name

"""experiments/bench/fig2_speed.py without its arms (each is a fresh clone and a full Fig. 2)."""

from __future__ import annotations

import pytest

from experiments.bench import fig2_speed
from experiments.common.provenance import REPO_ROOT


def test_the_summary_gives_each_arms_ratio_to_the_baseline_and_the_engines_to_threads():
    arms = {"baseline": {"make_reproduce_fig2_s": 500.0}, "threads": {"make_reproduce_fig2_s": 600.0},
            "processes": {"make_reproduce_fig2_s": 390.0}}
    out = fig2_speed.summary(arms)
    assert out["threads_over_baseline"] == 1.2 and out["threads_meets_goal"] is False
    assert out["processes_over_baseline"] == 0.78 and out["processes_meets_goal"] is True
    assert out["processes_over_threads"] == pytest.approx(0.65) and "pinned-processes_over_threads" not in out


def test_the_quick_figure_is_where_quick_writes_and_its_reproduction_reads_the_committed_files():
    assert fig2_speed.QUICK_FIGURE == "results/quick/calibrated/fig2"
    said = fig2_speed.reproduction(REPO_ROOT, fig2_speed.QUICK_FIGURE)
    assert set(said) >= {f"{fig2_speed.QUICK_FIGURE}/{n}" for n in ("summary.csv", "curves.csv", "manifest.json")}
    assert all(isinstance(v, str) and v for v in said.values())


def test_bad_arguments_are_refused_naming_them(capsys):
    with pytest.raises(SystemExit):
        fig2_speed.main(["--timeout", "0"])
    assert "--timeout must be >= 1, got 0" in capsys.readouterr().err

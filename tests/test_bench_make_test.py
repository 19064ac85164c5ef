"""experiments/bench/make_test.py without its arms (each is a fresh clone and a whole `make test`)."""

from __future__ import annotations

import pytest

from experiments.bench import make_test

OUTPUT = """........................................................................ [ 98%]
.........                                                                [100%]
============================= slowest 20 durations =============================
78.70s call     tests/test_split_invariance.py::test_the_obstacle_scene_computed_in_pieces_equals_it_whole
22.46s setup    tests/test_joint.py::test_joint_is_bit_identical_to_each_method_alone
(14 durations < 0.005s hidden.  Use -vv to show these durations.)
641 passed, 2 failed, 3 deselected, 8 warnings in 517.99s (0:08:37)
"""


def test_pytests_last_line_gives_the_counts_the_seconds_and_the_slowest_tests():
    out = make_test.pytest_summary(OUTPUT)
    assert (out["passed"], out["failed"], out["deselected"], out["pytest_s"]) == (641, 2, 3, 517.99)
    assert "warnings" not in out
    assert out["slowest"] == [[78.7, "call", "tests/test_split_invariance.py::test_the_obstacle_scene_computed_in_pieces_equals_it_whole"],
                              [22.46, "setup", "tests/test_joint.py::test_joint_is_bit_identical_to_each_method_alone"]]
    framed = make_test.pytest_summary("=== 3 passed, 1 error in 2.50s ===\n")
    assert (framed["passed"], framed["error"], framed["pytest_s"], framed["slowest"]) == (3, 1, 2.5, [])
    assert make_test.pytest_summary("make: *** [test] Error 2\n")["pytest_s"] is None


def test_the_summary_reads_each_arm_against_the_goal_and_today_against_the_baseline():
    arm = lambda test_s, venv_s, passed, exit_code=0: dict(make_test_s=test_s, from_scratch_s=test_s + venv_s,  # noqa: E731
                                                        passed=passed, make_test_exit=exit_code)
    out = make_test.summary({"baseline": arm(250.0, 45.0, 545), "head": arm(400.0, 70.0, 654)})
    assert out["head_over_baseline"] == 1.6 and out["head_tests_over_baseline"] == 1.2
    assert out["baseline_meets_goal"] is True and out["head_meets_goal"] is False and out["goal_from_scratch_s_max"] == 300
    assert make_test.summary({"head": arm(100.0, 40.0, 10, exit_code=2)}) == {"goal_from_scratch_s_max": 300,
                                                                                "head_meets_goal": False}


@pytest.mark.parametrize("argv, message", [(["--timeout", "0"], "--timeout must be >= 1, got 0"),
                                           (["--arms", "head", "head"], "--arms names an arm twice"),
                                           (["--baseline", "no-such-rev"], "--baseline must name a commit of this repository, got 'no-such-rev'")])
def test_bad_arguments_are_refused_naming_them(capsys, argv, message):
    with pytest.raises(SystemExit):
        make_test.main(argv)
    assert message in capsys.readouterr().err

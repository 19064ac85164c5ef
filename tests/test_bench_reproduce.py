"""`make bench-reproduce` (experiments/bench/reproduce.py) on hand-made manifests: wall times
beside their targets, resumed runs never compared, absent manifests keeping the previous entry."""

from __future__ import annotations

import json

from experiments.bench import reproduce


def fake_manifest(wall, resumed=None, train=None):
    return {"wall_time_s": wall, "command": "python -m experiments.paper fig2", "git_commit": "abc", "date_utc": "d",
            "device": {"cpu_count": 2}, "config": {"jobs": 2, "num_updates": 120}, "seeds": [0, 1],
            "resumed_updates": resumed or {}, "train_wall_time_s": train or {}}


def test_entry_compares_a_from_scratch_run_with_both_targets_and_sums_scenarios():
    e = reproduce.entry(fake_manifest(290.0, train={"goal": 50.0, "htron/obstacles": 100.0, "ppo/obstacles": 60.0}),
                        1200, 300)
    assert e["from_scratch"] and e["meets_limit_1200s"] and e["meets_goal_300s"] and e["jobs"] == 2
    assert e["train_seconds_per_scenario (summed over methods)"] == {"goal": 50.0, "obstacles": 160.0}
    slow = reproduce.entry(fake_manifest(301.0), 1200, 300)
    assert slow["meets_limit_1200s"] and not slow["meets_goal_300s"]


def test_a_resumed_run_is_listed_but_not_compared():
    e = reproduce.entry(fake_manifest(10.0, resumed={"goal": 60, "terrain": 0}), 1200, 300)
    assert not e["from_scratch"] and e["resumed_updates"] == {"goal": 60}
    assert not any(k.startswith("meets_") for k in e)


def test_main_collects_present_manifests_and_keeps_previous_entries_of_absent_ones(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "results" / "calibrated" / "fig2").mkdir(parents=True)
    (tmp_path / "results" / "calibrated" / "fig2" / "manifest.json").write_text(json.dumps(fake_manifest(250.0)))
    out = tmp_path / "reproduce.json"
    out.write_text(json.dumps({"runs": {"control": {"wall_time_s": 99.0, "wall_time_min": 1.6, "from_scratch": True,
                                                    "git_commit": "old"}}}))
    reproduce.main(["--out", str(out)])
    runs = json.loads(out.read_text())["runs"]
    assert runs["calibrated/fig2"]["wall_time_s"] == 250.0 and runs["calibrated/fig2"]["meets_goal_300s"]
    assert runs["control"]["wall_time_s"] == 99.0 and "absent at this collection" in runs["control"]["note"]
    assert "verdict" not in runs  # neither present nor collected before

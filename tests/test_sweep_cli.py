"""The sweep CLI (experiments.sweeps): grid parsing, clear errors, float hyperparameters vmapped in
one program, resume after a stop, cumulative wall time, and one CSV row per training episode.

Tiny: 20-step episodes with the C physics, started 3 m from the goal and facing it (so the
heading reward gives the learning rate something to change), 4 updates in chunks of 2, an
8-unit policy. The shared sweep (2 seeds x 2 learning rates) is compiled once per module."""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import os

import numpy as np
import pytest

from envs.config import NavConfig
from experiments.paper import settings as paper
from experiments.sweeps import grid as g
from experiments.sweeps import cli as sweep, programs
from experiments.sweeps.many import run_commands
from experiments.sweeps.process import xla_flags
from experiments.sweeps.runner import RunSpec, SweepStopped, code_fingerprint, run_sweep
from htron_jax.train import make_config

ARGV = ["--methods", "htron", "--scenarios", "goal", "--preset", "literal", "--seeds", "0-1", "--sigmas", "0.25",
        "--algo", "learning_rate=1e-3,1e-2", "hidden_sizes=8",
        "--env", "episode_length=20", "start_xy=5,4", "start_yaw=0", "--updates", "4", "--chunk", "2", "--jobs", "1"]


def cells_of(argv):
    return sweep.make_cells(sweep.parse_grid(sweep.parser().parse_args(argv)))


@pytest.fixture(scope="module")
def shared(tmp_path_factory):
    """The ARGV grid trained once, uninterrupted, checkpointed: (spec, result, checkpoint dir)."""
    (cell,) = cells_of(ARGV)
    ckpt = tmp_path_factory.mktemp("ckpt")
    return cell.spec, run_sweep(cell.spec, checkpoint_dir=str(ckpt)), ckpt


# ---------------------------------------------------------------------------- grid parsing
def test_seed_ranges_and_lists():
    assert g.parse_seeds(["0-5"]) == (0, 1, 2, 3, 4, 5)
    assert g.parse_seeds(["0,3,7"]) == (0, 3, 7)
    assert g.parse_seeds(["100-102", "7"]) == (100, 101, 102, 7)
    assert g.parse_seeds(["0-1,5"]) == (0, 1, 5)


def test_values_parse_to_the_field_types():
    env, algo = g.field_types(NavConfig), g.field_types(make_config("htron"))
    axes = dict(g.parse_assignments(
        ["goal_xy=8,4;0,0", "start_xy=-10,-5/None", "start_yaw=0,None", "end_at_goal=true,no",
         "n_trees=3", "goal_distance_range=10,20", "backend=c"], env, "--env"))
    assert axes == {"goal_xy": ((8.0, 4.0), (0.0, 0.0)), "start_xy": ((-10.0, -5.0), None),
                    "start_yaw": (0.0, None), "end_at_goal": (True, False), "n_trees": (3,),
                    "goal_distance_range": ((10.0, 20.0),), "backend": ("c",)}
    assert type(axes["n_trees"][0]) is int and type(axes["start_yaw"][0]) is float
    axes = dict(g.parse_assignments(["learning_rate=1e-3,3e-3", "grad_clip=1", "hidden_sizes=8;8,8;()",
                                     "distribution=gaussian,cauchy", "episodes_per_update=2"], algo, "--algo"))
    assert axes == {"learning_rate": (1e-3, 3e-3), "grad_clip": (1.0,), "hidden_sizes": ((8,), (8, 8), ()),
                    "distribution": ("gaussian", "cauchy"), "episodes_per_update": (2,)}
    assert type(axes["grad_clip"][0]) is float and type(axes["hidden_sizes"][1][0]) is int


def test_float_axes_are_vmapped_and_static_axes_make_cells():
    cells = cells_of(["--methods", "htron", "ppo", "--preset", "literal", "--seeds", "0-2", "--sigmas", "0.25,0.5",
                      "--algo", "learning_rate=1e-3,1e-2", "clip_eps=0.1,0.2", "hidden_sizes=8;8,8",
                      "--env", "episode_length=20,40"])
    assert len(cells) == 8  # 2 methods x 2 hidden_sizes x 2 episode lengths; floats are vmapped
    htron, ppo = cells[0].spec, cells[4].spec
    assert htron.float_grid == (("learning_rate", (1e-3, 1e-2)),)  # clip_eps: PPO's only
    assert ppo.float_grid == (("learning_rate", (1e-3, 1e-2)), ("clip_eps", (0.1, 0.2)))
    assert ppo.batch_shape == (3, 2, 2, 2) and len(ppo.runs()) == 24
    assert dict(htron.algo_overrides) == {"hidden_sizes": (8,)}
    assert dict(htron.env_overrides) == {"backend": "c", "episode_length": 20}
    assert cells[1].label == "htron/goal/hidden_sizes=8/episode_length=40"
    grid = sweep.parse_grid(sweep.parser().parse_args(["--seeds", "0-19", "--env", "goal_xy=8,4;0,0"]))
    assert sweep.default_out(grid) == "results/sweeps/htron_goal_calibrated_s0-19_sig0.25_u120_goal_xy=8_4+0_0"


def test_the_default_preset_is_the_reproductions_with_both_halves():
    """With no --preset a sweep trains exactly what `make reproduce-fig2` trains (same spec, same
    checkpoint key): the calibrated env options and each method's tuned learning rate."""
    grid = sweep.parse_grid(sweep.parser().parse_args([]))
    assert grid.preset == paper.DEFAULT_PRESET == "calibrated"
    for cell in cells_of(["--methods", *paper.COMPARED, "--scenarios", *paper.SCENARIOS]):
        fig2 = paper.run_spec(cell.spec.method, cell.spec.scenario, 0.25, quick=False, preset=paper.DEFAULT_PRESET)
        assert cell.spec.as_dict() == fig2.as_dict() and cell.spec.key() == fig2.key(), cell.label
    assert {c.spec.method: dict(c.spec.algo_overrides) for c in cells_of(["--methods", *paper.COMPARED])} == \
        paper.ALGO_PRESETS["calibrated"]


def test_explicit_values_win_over_the_preset():
    preset = paper.ALGO_PRESETS["calibrated"]["htron"]  # the study's choice: its learning rate and reading's fields
    (cell,) = cells_of(["--algo", "learning_rate=1e-3,1e-2", "--env", "linear_command=symmetric"])
    assert dict(cell.spec.algo_overrides) == {k: v for k, v in preset.items() if k != "learning_rate"}
    assert cell.spec.float_grid == (("learning_rate", (1e-3, 1e-2)),)
    env = dict(cell.spec.env_overrides)
    assert env["linear_command"] == "symmetric" and env["randomize_start_goal"] is True  # the rest of the preset stays
    (cell,) = cells_of(["--algo", "hidden_sizes=8"])
    assert dict(cell.spec.algo_overrides) == {**preset, "hidden_sizes": (8,)}
    (cell,) = cells_of(["--preset", "literal"])
    assert cell.spec.algo_overrides == () and dict(cell.spec.env_overrides) == {"backend": "c"}


def test_cells_differing_only_in_method_and_static_algo_values_share_one_program():
    cells = cells_of(["--methods", "htron", "ppo", "--seeds", "0-2", "--algo", "hidden_sizes=8;8,8",
                      "--env", "episode_length=20,40"])
    groups = programs.program_groups(cells)
    assert [len(g) for g in groups] == [4, 4]  # per episode length: 2 methods x 2 hidden_sizes
    for group in groups:
        assert len({c.spec.env_overrides for c in group}) == 1
        assert {c.spec.method for c in group} == {"htron", "ppo"}
    assert len(programs.program_groups(cells, joint=False)) == 8
    assert [len(g) for g in programs.program_groups(cells + cells[:2])] == [4, 4]  # a repeated spec trains once
    # a float axis only PPO has gives it another float grid, hence its own program
    cells = cells_of(["--methods", "htron", "ppo", "--algo", "clip_eps=0.1,0.2"])
    assert sorted(len(g) for g in programs.program_groups(cells)) == [1, 1]


def test_a_spec_without_float_grid_keeps_its_checkpoint_key(monkeypatch):
    """A spec without float_grid keeps the key (and checkpoint) of the formula without it; the
    key names the XLA flags, which change the numbers, so a run never resumes under others."""
    spec = RunSpec("htron", "goal", seeds=(0, 1), num_updates=30)
    old = {"method": "htron", "scenario": "goal", "seeds": [0, 1], "sigmas": [0.25], "num_updates": 30,
           "chunk_updates": 10, "env_overrides": {"backend": "c"}, "algo_overrides": {}, "code": code_fingerprint(),
           "xla_flags": xla_flags()}
    digest = hashlib.sha256(json.dumps(old, sort_keys=True, default=str).encode()).hexdigest()[:12]
    assert spec.key() == f"htron-goal-{digest}"
    assert RunSpec("htron", "goal", float_grid=(("learning_rate", (1e-3,)),)).key() != RunSpec("htron", "goal").key()
    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", "") + " --xla_cpu_enable_fast_min_max=false")
    assert spec.key() != f"htron-goal-{digest}"


# ---------------------------------------------------------------------------- errors
@pytest.mark.parametrize("argv, message", [
    (["--methods", "htorn"], "--methods: method must be one of \\[.*'htron'.*got 'htorn'"),
    (["--scenarios", "gaol"], "--scenarios: unknown 'gaol'; valid: \\['goal'"),
    (["--algo", "learning_rat=1e-3"], "unknown field 'learning_rat'; valid: .*'learning_rate'"),
    (["--env", "goal_yx=1,2"], "--env: unknown field 'goal_yx'; valid: .*'goal_xy'"),
    (["--algo", "learning_rate=fast"], "--algo learning_rate: 'fast' is not a valid float"),
    (["--env", "n_trees=2.5"], "--env n_trees: '2.5' is not a valid int"),
    (["--env", "goal_xy=8,4,1"], "--env goal_xy: '8,4,1' is not a valid tuple.*2 comma-separated"),
    (["--env", "end_at_goal=maybe"], "'maybe' is not a valid bool"),
    (["--seeds"], "--seeds: empty grid"),
    (["--seeds", "5-2"], "--seeds: '5-2' is not a seed or a range"),
    (["--seeds", "0-3,2"], "--seeds: seed\\(s\\) \\[2\\] given more than once"),
    (["--sigmas"], "--sigmas: empty grid"),
    (["--sigmas", "-0.5"], "--sigmas: values must be positive finite numbers, got '-0.5'"),
    (["--methods"], "--methods: empty grid"),
    (["--algo", "learning_rate="], "--algo learning_rate: empty value"),
    (["--algo", "learning_rate=1e-3,"], "--algo learning_rate: empty value"),
    (["--algo", "gamma=0.9", "gamma=0.99"], "duplicate axis 'gamma'"),
    (["--algo", "gamma=0.9,0.9"], "a value is given more than once"),
    (["--algo", "gamma"], "'gamma' is not field=value"),
    (["--algo", "num_updates=3"], "unknown field 'num_updates'"),  # --updates sets it
    (["--updates", "0"], "--updates must be a positive integer, got 0"),
    (["--chunk", "-1"], "--chunk must be a positive integer, got -1"),
    (["--algo", "learning_rate=1e-3,-1"], "htron/goal: learning_rate must be a finite number > 0, got -1.0"),
    (["--env", "episode_length=0"], "htron/goal/episode_length=0: NavConfig: episode_length must be a positive"),
    (["--preset", "calibratd"], "--preset must be one of \\[.*'literal'.*got 'calibratd'"),
    (["--algo", "action_bound=0.5,2"], "htron/goal: action_bound=.*2.* exceeds the env's own action bound "
                                       "HtronNavEnv.action_bound=1.0"),
    (["--jobs", "0"], "--jobs must be a positive integer, got 0"),
    (["--jobs", "-3"], "--jobs must be a positive integer, got -3"),
    (["--eval-episodes", "-1"], "--eval-episodes must be a non-negative integer, got -1"),
    (["--updates", "99999999999"], "--updates must be <= 2147483647 \\(an int32\\), got 99999999999"),
    (["--chunk", str(2**31)], "--chunk must be <= 2147483647"),
    (["--sigmas", "nan"], "--sigmas: values must be positive finite numbers, got 'nan'"),
    (["--sigmas", "inf"], "--sigmas: values must be positive finite numbers, got 'inf'"),
    (["--sigmas", "1e39"], "--sigmas: values must be positive finite numbers, got '1e39' \\(float32"),
    (["--seeds", str(2**64)], f"--seeds: seeds must be <= {2**32 - 1} .*got '{2**64}'"),
    (["--seeds", str(2**32)], f"--seeds: seeds must be <= {2**32 - 1}"),  # PRNGKey(2**32) is PRNGKey(0)
    (["--seeds", f"0-{2**40}"], "--seeds: seeds must be <= "),
    (["--seeds", "0-100000"], "--seeds: more than 100000 seeds \\(at '0-100000'\\)"),
    (["--algo", "learning_rate=nan"], "--algo learning_rate: 'nan' is not a valid float"),
    (["--algo", "learning_rate=inf"], "htron/goal: learning_rate must be a finite number > 0, got inf"),
    (["--algo", "learning_rate=1e39"], "--algo learning_rate: '1e39' is not a valid float \\(beyond float32"),
    (["--algo", "hidden_sizes=0"], "hidden_sizes=0: hidden_sizes must be a tuple of integers >= 1, got \\(0,\\)"),
    (["--algo", f"hidden_sizes={2**31}"], "hidden_sizes must hold widths <= 2147483647"),
    (["--algo", "gamma=1.5"], "htron/goal: gamma must be in \\(0.0, 1.0\\), got 1.5"),
    (["--algo", "episodes_per_update=0"], "episodes_per_update must be an integer >= 1, got 0"),
    (["--env", "episode_length=1e9"], "--env episode_length: '1e9' is not a valid int"),
    (["--env", "episode_length=1000000000"], "NavConfig: episode_length must be <= 16777216"),
    (["--env", "n_trees=1000000"], "NavConfig: n_trees=1000000 is more than the 15625 trees a 100 m map holds"),
    (["--env", "n_trees=-1"], "NavConfig: n_trees must be a non-negative integer, got -1"),
    (["--env", f"terrain_seed={2**32}"], "NavConfig: terrain_seed must be <= 4294967295"),
    (["--env", "terrain_grid=46341"], "NavConfig: terrain_grid must be >= 8 with terrain_grid\\*\\*2 <= 2147483647"),
    (["--env", "start_yaw=inf"], "NavConfig: start_yaw must be a finite number of radians or None, got inf"),
    (["--env", "goal_distance_range=10,inf"], "NavConfig: goal_distance_range must satisfy 0 < low <= high"),
    (["--env", "max_speed=1e300"], "--env max_speed: '1e300' is not a valid float \\(beyond float32"),
    (["--env", "elevation_map=/no/such/map.npy"], "elevation_map '/no/such/map.npy' is not a file"),
])
def test_bad_input_names_the_bad_value(argv, message):
    with pytest.raises(ValueError, match=message):
        cells_of(argv)


def test_cli_reports_errors_without_a_traceback(capsys):
    with pytest.raises(SystemExit) as e:
        sweep.main(["--env", "goal_xy=8;0,0"])
    assert e.value.code == 2
    assert "--env goal_xy: '8' is not a valid tuple" in capsys.readouterr().err


# ---------------------------------------------------------------------------- training
def test_vmapped_learning_rates_equal_each_run_alone(shared):
    """Learning rate is a traced config leaf: both values train in one program, and each matches
    the program that trains it alone: bit-identical on CPU (measured); on an accelerator XLA may
    order a batched reduction differently at another batch size, so there only allclose."""
    import jax

    spec, result, _ = shared
    assert result.metrics["return"].shape == (2, 1, 2, 4, 1)  # [seed, sigma, learning rate, update, episode]
    kernel = result.params["policy"]["params"]["out"]["kernel"]
    assert not np.allclose(kernel[:, :, 0], kernel[:, :, 1])  # the learning rate changes the result
    same = (np.testing.assert_array_equal if jax.default_backend() == "cpu"
            else lambda a, b, err_msg: np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6, err_msg=err_msg))
    for k, lr in enumerate((1e-3, 1e-2)):
        alone = run_sweep(dataclasses.replace(spec, float_grid=(("learning_rate", (lr,)),)))
        for name in result.metrics:
            same(alone.metrics[name][:, :, 0], result.metrics[name][:, :, k], err_msg=f"{name} lr={lr}")
        same(alone.params["policy"]["params"]["out"]["kernel"][:, :, 0], kernel[:, :, k], err_msg=f"kernel lr={lr}")


def test_resume_after_a_stop_is_identical_and_keeps_the_total_wall_time(tmp_path, shared):
    from flax import serialization

    spec, uninterrupted, _ = shared
    with pytest.raises(SweepStopped):
        run_sweep(spec, checkpoint_dir=str(tmp_path), stop_after_chunks=1)
    (ckpt,) = tmp_path.glob("*.msgpack")
    first_wall = float(serialization.msgpack_restore(ckpt.read_bytes())["wall_s"])
    assert first_wall > 0
    resumed = run_sweep(spec, checkpoint_dir=str(tmp_path))
    assert resumed.resumed_from == 2
    for name in uninterrupted.metrics:
        np.testing.assert_array_equal(resumed.metrics[name], uninterrupted.metrics[name], err_msg=name)
    assert resumed.wall_time_s > first_wall  # the first process's time is counted, not lost


def test_cli_writes_one_row_per_episode_and_resumed_runs_keep_their_wall_time(tmp_path, shared):
    """The CLI with the fixture's grid restores its finished checkpoint (same key), so this also
    checks that a run restored from a checkpoint reports its training time, not 0.0 s."""
    spec, result, ckpt = shared
    out = sweep.main([*ARGV, "--out", str(tmp_path / "out"), "--checkpoints", str(ckpt)])
    rows = list(csv.DictReader(open(f"{out}/episodes.csv")))
    axes = ["method", "scenario", "seed", "sigma", "learning_rate", "hidden_sizes", "episode_length",
            "start_xy", "start_yaw"]
    assert list(rows[0])[:len(axes) + 1] == axes + ["episode"]
    assert list(rows[0])[len(axes) + 1:] == sorted(result.metrics)
    assert len(rows) == 2 * 1 * 2 * 4  # seeds x sigmas x learning rates x episodes
    assert {(r["seed"], r["learning_rate"]) for r in rows} == {(s, lr) for s in "01" for lr in ("0.001", "0.01")}
    row = next(r for r in rows if r["seed"] == "1" and r["learning_rate"] == "0.01" and r["episode"] == "3")
    assert row["start_xy"] == "5,4" and row["hidden_sizes"] == "8"
    assert float(row["return"]) == pytest.approx(float(result.metrics["return"][1, 0, 1, 2, 0]), rel=1e-5)
    summary = list(csv.DictReader(open(f"{out}/summary.csv")))
    assert len(summary) == 2 and {r["learning_rate"] for r in summary} == {"0.001", "0.01"}
    assert {"final_return_mean", "final_return_ci95", "frac_reached_halfway", "frac_reached_goal"} <= set(summary[0])
    manifest = json.load(open(f"{out}/manifest.json"))
    for key in ("command", "git_commit", "config", "seeds", "packages", "device", "wall_time_s"):
        assert key in manifest, key
    (label,) = manifest["resumed_updates"]
    assert manifest["resumed_updates"][label] == 4 and manifest["config"]["run_keys"][label] == spec.key()
    assert manifest["train_wall_time_s"][label] == pytest.approx(result.wall_time_s, abs=1.0)
    assert float(summary[0]["train_wall_s"]) > 0


def test_a_failing_evaluation_leaves_no_half_written_folder(tmp_path, shared, monkeypatch):
    """Every output is computed (evaluation compiles) before the first file is written."""
    spec, result, ckpt = shared

    def broken(*args):
        raise RuntimeError("evaluation broke")

    monkeypatch.setattr(sweep, "evaluate", broken)
    with pytest.raises(RuntimeError, match="evaluation broke"):
        sweep.main([*ARGV, "--eval-episodes", "2", "--out", str(tmp_path / "out"), "--checkpoints", str(ckpt)])
    assert not (tmp_path / "out").exists()


def test_checkpoints_from_before_the_wall_time_field_still_restore(tmp_path, shared):
    from flax import serialization

    spec, result, ckpt = shared
    (path,) = ckpt.glob("*.msgpack")
    saved = serialization.msgpack_restore(path.read_bytes())
    del saved["wall_s"]
    (tmp_path / path.name).write_bytes(serialization.msgpack_serialize(saved))
    restored = run_sweep(spec, checkpoint_dir=str(tmp_path))
    assert restored.resumed_from == 4 and 0 <= restored.wall_time_s < result.wall_time_s
    np.testing.assert_array_equal(restored.metrics["return"], result.metrics["return"])


def test_commands_trained_together_write_what_each_writes_alone(tmp_path, shared):
    """experiments.sweeps.many: ARGV (htron) and the same grid for Reinforce share one joint
    program; ARGV's folder holds exactly the fixture's (alone) numbers, and both manifests name
    the shared run."""
    spec, result, _ = shared
    a, b = [*ARGV, "--out", str(tmp_path / "a")], [*ARGV, "--methods", "reinforce", "--out", str(tmp_path / "b")]
    outs = run_commands([a, b], str(tmp_path / "ckpt"), jobs=1)
    assert outs == [str(tmp_path / "a"), str(tmp_path / "b")]
    command = sweep.prepare(a)
    alone = sweep.per_episode_csv(command.grid, command.cells, [result.metrics], "episode")
    assert open(f"{outs[0]}/episodes.csv", newline="").read() == alone
    assert {r["method"] for r in csv.DictReader(open(f"{outs[1]}/episodes.csv"))} == {"reinforce"}
    ma, mb = (json.load(open(f"{o}/manifest.json")) for o in outs)
    assert ma["shared_run"]["id"] == mb["shared_run"]["id"] and len(ma["shared_run"]["commands"]) == 2
    assert ma["config"]["programs"] == mb["config"]["programs"] and ma["config"]["programs"][0].startswith("joint(")
    assert ma["shell_command"].endswith(f"--out {tmp_path / 'a'}")
    with pytest.raises(ValueError, match="same folder"):
        run_commands([a, a], str(tmp_path / "ckpt"))

"""Train any grid of methods x scenarios x seeds x sigmas x hyperparameters: `python -m experiments.sweeps`.

    python -m experiments.sweeps --methods htron reinforce --scenarios goal terrain --seeds 0-19 \\
        --sigmas 0.1 0.25 0.5 --algo learning_rate=1e-3,3e-3,1e-2 grad_clip=1 --updates 120
    python -m experiments.sweeps --methods ppo --env 'goal_xy=8,4;0,0' start_yaw=0,None --seeds 0,3,7

Seeds: ranges and lists (0-19, 0,3,7, 100-105). --preset (default calibrated, as make
reproduce-*) sets both halves: its env options and each method's tuned fields (its learning
rate); --preset literal reads the paper literally. --algo takes any field of the methods'
configs (a field only some methods have applies to those), --env any NavConfig field; both win
over the preset. --backend mjx trains on MJX (default c, under results/mjx/sweeps/); --env
backend=c,mjx makes the engine a grid axis instead. A comma list is a grid axis; tuple-valued fields
(goal_xy, start_xy, goal_distance_range, hidden_sizes) separate values with ';' (quote it) or
'/' and components with ','.

Each cell (method, scenario, static values) vmaps seeds x sigmas x every float hyperparameter
of --algo (learning_rate, gamma, grad_clip, ...); ints, strings, tuples and every --env field
make one cell per value. Cells that differ only in method and static --algo values train in ONE
joint program (experiments/sweeps/many.py; each cell's numbers are the ones it gives alone,
so --separate changes only the speed). Programs run --jobs at a time in threads (or as tasks on
a Dask cluster with --scheduler: the same bytes) and checkpoint
every --chunk updates: rerun the same command to resume a killed sweep. Writes to
--out: episodes.csv (one row per training episode, a column per axis, then every episode
metric), summary.csv (per cell and sigma), eval.csv with --eval-episodes, and manifest.json.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import hashlib
import io
import itertools
import os
import re
import shlex
import sys
import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from envs.config import SCENARIOS, NavConfig
from envs.nav_env import HtronNavEnv
from envs.presets import preset_overrides
from experiments.common.backend import DEFAULT_BACKEND, add_backend_argument, backend_folder, check_backend
from experiments.common.presets import DEFAULT_PRESET, PRESETS, algo_overrides
from experiments.common.provenance import (add_allow_dirty_argument, atomic_write_csv, atomic_write_json,
                                           atomic_write_text, manifest, refuse_dirty_tree)
from experiments.common.stats import mean_ci95
from experiments.sweeps import grid as g
from experiments.sweeps import programs as scheduling
from experiments.sweeps.runner import RUNNER_SET_ALGO_FIELDS, RunSpec, algo_config, build, check_float_grid, float_leaves
from htron_jax import registry
from htron_jax.config import check_action_bound
from htron_jax.train import evaluate_action_fn, make_config

DEFAULT_ENV = {"backend": "c"}  # the C engine: the fast CPU path the reproduction uses
LAST = 20  # summary: mean return of the last LAST training episodes of each seed


@dataclasses.dataclass(frozen=True)
class Cell:
    """One compiled program: a RunSpec and the static axis values that made it."""

    spec: RunSpec
    static: tuple  # ((field, value), ...) of the --algo/--env axes fixed in this cell

    @property
    def label(self):
        return "/".join([self.spec.method, self.spec.scenario, *(f"{k}={g.format_value(v)}" for k, v in self.static)])


@dataclasses.dataclass(frozen=True)
class Grid:
    methods: tuple
    scenarios: tuple
    seeds: tuple
    sigmas: tuple
    algo: tuple  # ((field, values), ...)
    env: tuple
    updates: int
    chunk: int
    preset: str = DEFAULT_PRESET  # both halves of it under the --env and --algo values
    backend: str = "c"  # --backend: the engine of every cell (an --env backend axis wins)

    @property
    def axes(self):
        return ["method", "scenario", "seed", "sigma", *(k for k, _ in self.algo), *(k for k, _ in self.env)]


def _unique(values, option, valid=None):
    if not values:
        raise ValueError(f"{option}: empty grid, give at least one value")
    for v in values:
        if valid is not None and v not in valid:
            raise ValueError(f"{option}: unknown {v!r}; valid: {list(valid)}")
    if len(set(values)) != len(values):
        raise ValueError(f"{option}: a value is given more than once in {list(values)}")
    return tuple(values)


def parse_grid(args) -> Grid:
    """The validated grid of parsed command-line args; ValueError names any bad value."""
    methods = _unique([m for t in args.methods for m in t.split(",") if m], "--methods")
    defaults = {}
    for m in methods:
        try:
            defaults[m] = make_config(m)
        except ValueError as e:
            raise ValueError(f"--methods: {e}") from None
    scenarios = _unique([s for t in args.scenarios for s in t.split(",") if s], "--scenarios", SCENARIOS)
    algo_fields = {k: v for c in defaults.values() for k, v in g.field_types(c).items() if k not in RUNNER_SET_ALGO_FIELDS}
    env_fields = {k: v for k, v in g.field_types(NavConfig).items() if k != "scenario"}
    algo = g.parse_assignments(args.algo, algo_fields, "--algo")
    env = g.parse_assignments(args.env, env_fields, "--env")
    clash = sorted({k for k, _ in algo} & {k for k, _ in env})
    if clash:
        raise ValueError(f"duplicate axes {clash} in both --algo and --env")
    for option, low in (("updates", 1), ("chunk", 1), ("jobs", 1), ("eval_episodes", 0)):
        g.check_count(f"--{option.replace('_', '-')}", getattr(args, option, low), low)
    if args.preset not in PRESETS:
        raise ValueError(f"--preset must be one of {sorted(PRESETS)}, got {args.preset!r}")
    backend = getattr(args, "backend", None)
    if backend is not None and any(k == "backend" for k, _ in env):
        raise ValueError(f"--backend {backend} and an --env backend axis: give the engine once")
    return Grid(methods, scenarios, g.parse_seeds(args.seeds), g.parse_floats(args.sigmas, "--sigmas"),
                algo, env, args.updates, args.chunk, args.preset, check_backend(backend or DEFAULT_BACKEND))


def make_cells(grid: Grid) -> list:
    """One validated Cell per (method, scenario, static values); float --algo axes are vmapped."""
    cells = []
    for method in grid.methods:
        default = make_config(method)
        fields, leaves = {f.name for f in dataclasses.fields(default)}, float_leaves(default)
        mine = [(k, v) for k, v in grid.algo if k in fields]  # a field other methods lack: not an axis here
        floats = tuple((k, v) for k, v in mine if k in leaves)
        static = [(k, v) for k, v in mine if k not in leaves]
        for scenario in grid.scenarios:
            for values in itertools.product(*(v for _, v in static + list(grid.env))):
                fixed = tuple(zip((k for k, _ in static + list(grid.env)), values))
                explicit = dict(mine)  # an --algo field, axis or not, beats the preset's value
                preset_algo = tuple((k, v) for k, v in sorted(algo_overrides(grid.preset, method).items())
                                    if k not in explicit)
                algo_over, env_fixed = preset_algo + fixed[:len(static)], fixed[len(static):]
                env_over = {**DEFAULT_ENV, "backend": grid.backend, **preset_overrides(grid.preset, scenario), **dict(env_fixed)}
                spec = RunSpec(method, scenario, grid.seeds, grid.sigmas, grid.updates, grid.chunk,
                               tuple(env_over.items()), algo_over, floats)
                cell = Cell(spec, fixed)
                try:
                    nav = NavConfig(scenario=scenario, **env_over).validate()
                    if nav.elevation_map is not None and not os.path.isfile(nav.elevation_map):
                        raise ValueError(f"elevation_map {nav.elevation_map!r} is not a file")
                    config = algo_config(method, nav.episode_length, grid.updates, dict(algo_over))
                    check_float_grid(config, floats)
                    check_action_bound(HtronNavEnv, np.asarray(dict(floats).get("action_bound", 0.0)))
                    spec.validate()
                except ValueError as e:
                    raise ValueError(f"{cell.label}: {e}") from None
                cells.append(cell)
    return cells


def default_out(grid: Grid) -> str:
    s = grid.seeds
    seeds = f"{s[0]}-{s[-1]}" if s == tuple(range(s[0], s[-1] + 1)) and len(s) > 1 else "+".join(map(str, s))
    parts = ["+".join(grid.methods), "+".join(grid.scenarios), grid.preset, f"s{seeds}",
             "sig" + "+".join(f"{x:g}" for x in grid.sigmas), f"u{grid.updates}",
             *(f"{k}={'+'.join(g.format_value(v) for v in vals)}" for k, vals in grid.algo + grid.env)]
    name = re.sub(r"[^A-Za-z0-9._=+-]", "_", "_".join(parts))
    if len(name) > 120:
        name = name[:100] + "_" + hashlib.sha1(name.encode()).hexdigest()[:8]
    return backend_folder(os.path.join("results", "sweeps", name), grid.backend)


def run_axes(grid: Grid, cell: Cell):
    """(batch index, {axis: value}) for every run of a cell, in the order of spec.batch_shape."""
    spec, fixed = cell.spec, dict(cell.static)
    for index, run in zip(np.ndindex(*spec.batch_shape), spec.runs()):
        values = {**fixed, **dict(zip((k for k, _ in spec.float_grid), run[2:]))}
        axes = {"method": spec.method, "scenario": spec.scenario, "seed": run[0], "sigma": run[1]}
        axes.update({k: g.format_value(values[k]) if k in values else "" for k in grid.axes[4:]})
        yield index, axes


def per_episode_csv(grid, cells, metrics_of, episode_column: str) -> str:
    """One row per episode of every run: the axes, the episode number, then every metric, sorted."""
    keys = sorted({k for m in metrics_of for k in m})
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow([*grid.axes, episode_column, *keys])
    for cell, metrics in zip(cells, metrics_of):
        for index, axes in run_axes(grid, cell):
            per = {k: metrics[k][index].reshape(-1) for k in keys if k in metrics}
            for e in range(len(per["return"])):
                w.writerow([*axes.values(), e + 1, *(f"{per[k][e]:.6g}" if k in per else "" for k in keys)])
    return buf.getvalue()


def summary_rows(grid, cells, results, evals=None):
    """Per (cell, sigma, float values): mean and 95% CI over seeds of the last-LAST-episode return,
    the fractions of training episodes reaching the halfway bump and the goal."""
    rows = []
    for c, (cell, r) in enumerate(zip(cells, results)):
        groups = {}
        for index, axes in run_axes(grid, cell):
            groups.setdefault(index[1:], ({k: v for k, v in axes.items() if k != "seed"}, []))[1].append(index)
        for _, (axes, indices) in groups.items():
            episodes = lambda k, m=r.metrics: np.stack([m[k][i].reshape(-1) for i in indices])  # noqa: E731
            ret = episodes("return")
            mean, half = mean_ci95(ret[:, -LAST:].mean(1)[:, None])
            row = dict(**axes, n_seeds=len(indices), episodes=ret.shape[1],
                       final_return_mean=float(mean[0]), final_return_ci95=float(half[0]),
                       frac_reached_halfway=float(np.mean(episodes("reached_halfway") > 0)),
                       frac_reached_goal=float(np.mean(episodes("reached_goal") > 0)))
            if evals:
                ev = lambda k, m=evals[c]: np.stack([m[k][i] for i in indices])  # noqa: E731
                row.update(eval_return_mean=float(ev("return").mean()),
                           eval_frac_reached_halfway=float(np.mean(ev("reached_halfway") > 0)),
                           eval_frac_reached_goal=float(np.mean(ev("reached_goal") > 0)))
            rows.append(dict(**row, train_wall_s=round(r.wall_time_s, 1)))
    return rows


def evaluate(cell: Cell, result, num_episodes: int) -> dict:
    """Metrics [*batch_shape, num_episodes] of each trained policy's mean action (rng 10000 + seed)."""
    env, config, trainer = build(cell.spec)
    shape, runs = cell.spec.batch_shape, cell.spec.runs()
    params = jax.tree.map(lambda x: x.reshape((-1,) + x.shape[len(shape):]), result.policy)
    rngs = jnp.stack([jax.random.PRNGKey(10_000 + run[0]) for run in runs])
    names = [k for k, _ in cell.spec.float_grid]
    bounds = jnp.asarray([dict(zip(names, run[2:])).get("action_bound", config.action_bound) for run in runs])

    def one(policy_params, rng, bound):
        act = trainer.algorithm.make_policy(policy_params, deterministic=True)
        return evaluate_action_fn(env, lambda obs: act(obs, None), rng, num_episodes, env.config.episode_length, bound)

    out = jax.jit(jax.vmap(one))(params, rngs, bounds)
    return {k: np.asarray(v).reshape(shape + (num_episodes,)) for k, v in out.items()}


def parser():
    p = argparse.ArgumentParser(prog="python -m experiments.sweeps", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--methods", nargs="*", default=["htron"], help=" ".join(registry.names()) + " (default htron)")
    p.add_argument("--scenarios", nargs="*", default=["goal"], help=" ".join(SCENARIOS) + " (default goal)")
    p.add_argument("--seeds", nargs="*", default=["0-5"], help="ranges and lists: 0-19, 0,3,7 (default 0-5)")
    p.add_argument("--sigmas", nargs="*", default=["0.25"], help="policy scales (default 0.25, as the paper)")
    p.add_argument("--algo", nargs="*", default=[], metavar="FIELD=V[,V...]", help="algorithm config fields")
    p.add_argument("--env", nargs="*", default=[], metavar="FIELD=V[,V...]", help="NavConfig fields")
    add_backend_argument(p, default=None)
    p.add_argument("--preset", default=DEFAULT_PRESET,
                   help=f"{' or '.join(sorted(PRESETS))} (default {DEFAULT_PRESET}, as make reproduce-*): its env "
                        "options and each method's tuned fields, under the --env and --algo values")
    p.add_argument("--updates", type=int, default=120,
                   help="policy updates (= training episodes at 1 per update; default 120)")
    p.add_argument("--chunk", type=int, default=10, help="updates between checkpoints (default 10)")
    p.add_argument("--out", default=None, help="results folder (default results/sweeps/<name from the grid>)")
    p.add_argument("--checkpoints", default=None,
                   help="checkpoint folder (default OUT/checkpoints; results/checkpoints shares the reproduction's)")
    p.add_argument("--jobs", type=int, default=max(1, min(4, os.cpu_count() or 1)),
                   help="programs run at once (default min(4, CPUs))")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a Dask scheduler (tcp://host:8786): each program is one task on its cluster "
                        "(default $DASK_SCHEDULER_ADDRESS, else in this process; docs/cluster.md)")
    p.add_argument("--eval-episodes", type=int, default=0, help="also evaluate each policy's mean action")
    p.add_argument("--separate", action="store_true",
                   help="one program per cell (default: cells that differ only in method and --algo values "
                        "share one joint program; the numbers are the same)")
    return add_allow_dirty_argument(p)


class Command(NamedTuple):
    """One validated sweep command line: its args, grid, cells and output folder."""

    argv: list
    args: argparse.Namespace
    grid: Grid
    cells: list
    out: str


def prepare(argv) -> Command:
    """The Command of `argv`; a bad value exits with argparse's error naming it."""
    p = parser()
    args = p.parse_args(argv)
    try:
        grid = parse_grid(args)
        cells = make_cells(grid)
        out = args.out or default_out(grid)
        for option, path in (("--out", out), ("--checkpoints", args.checkpoints)):
            if path is not None and os.path.exists(path) and not os.path.isdir(path):
                raise ValueError(f"{option} {path!r} exists and is not a folder")
    except ValueError as e:
        p.error(str(e))
    return Command(list(argv), args, grid, cells, out)


def write_outputs(command: Command, results, programs, jobs, t0, **extra):
    """episodes.csv, summary.csv, eval.csv (with --eval-episodes) and manifest.json of one command."""
    argv, args, grid, cells, out = command
    # all computed (evaluation compiles) before the first write: a failure leaves no half-written folder
    episodes = per_episode_csv(grid, cells, [r.metrics for r in results], "episode")
    outputs = ["episodes.csv", "summary.csv"]
    evals = None
    if args.eval_episodes:
        evals = [evaluate(c, r, args.eval_episodes) for c, r in zip(cells, results)]
        eval_csv = per_episode_csv(grid, cells, evals, "eval_episode")
        outputs.append("eval.csv")
    rows = summary_rows(grid, cells, results, evals)
    atomic_write_text(os.path.join(out, "episodes.csv"), episodes)
    if evals:
        atomic_write_text(os.path.join(out, "eval.csv"), eval_csv)
    atomic_write_csv(os.path.join(out, "summary.csv"), rows)
    fmt = {k: [g.format_value(x) for x in v] for k, v in grid.algo + grid.env}
    atomic_write_json(os.path.join(out, "manifest.json"), manifest(
        config={"methods": grid.methods, "scenarios": grid.scenarios, "preset": grid.preset, "sigmas": grid.sigmas,
                "algo_axes": {k: fmt[k] for k, _ in grid.algo}, "env_axes": {k: fmt[k] for k, _ in grid.env},
                "default_env": DEFAULT_ENV, "backend": grid.backend, "num_updates": grid.updates, "chunk_updates": grid.chunk,
                "jobs": jobs, "eval_episodes": args.eval_episodes, "summary_last_episodes": LAST,
                "programs": programs, "run_keys": {c.label: r.spec.key() for c, r in zip(cells, results)},
                "specs": {c.label: c.spec.as_dict() for c in cells}},
        seeds=grid.seeds, wall_time_s=time.time() - t0,
        train_wall_time_s={c.label: round(r.wall_time_s, 2) for c, r in zip(cells, results)},
        resumed_updates={c.label: r.resumed_from for c, r in zip(cells, results)}, outputs=outputs,
        shell_command=shlex.join(["python", "-m", "experiments.sweeps", *argv]), **extra))
    print(f"wrote {out}/ ({len(cells)} cells in {len(programs)} programs, "
          f"{sum(len(c.spec.runs()) for c in cells)} runs) in {time.time() - t0:.0f} s")
    return out


def main(argv=None):
    t0, command = time.time(), prepare(sys.argv[1:] if argv is None else list(argv))
    args = command.args
    refuse_dirty_tree(args.allow_dirty, command.out)
    engine = []  # how its programs ran, for the manifest
    checkpoints = args.checkpoints or os.path.join(command.out, "checkpoints")
    results, programs = scheduling.train_cells(command.cells, checkpoints, args.jobs, joint=not args.separate,
                                               scheduler=args.scheduler, engine_fn=engine.append)
    programs = list(dict.fromkeys(programs))
    return write_outputs(command, results, programs, min(args.jobs, len(programs)), t0, engine=engine)


if __name__ == "__main__":
    main()

"""Reproduce the paper's figures and table: `python -m experiments.reproduce {fig1,fig2,fig3,table1,fig4}`.

Every target writes PNG/CSV/markdown plus `manifest.json` (command, git commit, config, seeds,
package versions, device, wall time) under `results/<target>/` (`results/quick/<target>/` with
--quick). Training sweeps checkpoint under `results/checkpoints/` after every chunk, so a killed
run resumes where it stopped, and targets that need the same trained policies (fig2, table1,
fig4) share them instead of training twice.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import os
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

METHODS = ("htron", "reinforce", "ppo", "trpo", "ppo_cauchy", "trpo_cauchy")
GAUSSIAN = ("reinforce", "ppo", "trpo")
SCENARIOS = ("goal", "obstacles", "terrain")
LABELS = {"htron": "HTRON (ours)", "reinforce": "Reinforce", "ppo": "PPO", "trpo": "TRPO",
          "ppo_cauchy": "PPO (Cauchy)", "trpo_cauchy": "TRPO (Cauchy)", "dwa": "DWA", "ego_graph": "Ego-graph"}
COLORS = {"htron": "tab:red", "reinforce": "tab:blue", "ppo": "tab:green", "trpo": "tab:purple",
          "ppo_cauchy": "tab:olive", "trpo_cauchy": "tab:brown", "dwa": "tab:gray", "ego_graph": "black"}
SCENARIO_TITLES = {"goal": "(a) Goal reaching", "obstacles": "(b) Obstacle avoidance", "terrain": "(c) Uneven terrain"}

# Paper, Fig. 2 caption: 300-step episodes, ~100-140 training episodes (30k-42k steps), 6 seeds.
FULL = dict(seeds=(0, 1, 2, 3, 4, 5), num_updates=120, chunk_updates=10, eval_episodes_per_seed=17)
QUICK = dict(seeds=(0, 1), num_updates=15, chunk_updates=5, eval_episodes_per_seed=10)
ROOT = "results"


def settings(quick: bool):
    return QUICK if quick else FULL


def out_dir(target: str, quick: bool):
    return os.path.join(ROOT, "quick", target) if quick else os.path.join(ROOT, target)


def checkpoint_dir():
    return os.path.join(ROOT, "checkpoints")


def sigma_for(method: str, figure: str) -> float:
    """Fig. 2: sigma 0.25 for every method; Fig. 3: sigma 0.5 for the Gaussian baselines."""
    return 0.5 if (figure == "fig3" and method in GAUSSIAN) else 0.25


def run_spec(method, scenario, sigma, quick):
    from experiments.runner import RunSpec

    s = settings(quick)
    return RunSpec(method=method, scenario=scenario, seeds=s["seeds"], sigmas=(sigma,),
                   num_updates=s["num_updates"], chunk_updates=s["chunk_updates"])


# Relative cost of a run (measured on 2 cores): the lidar makes obstacles the slowest scenario,
# PPO/TRPO updates cost more than Reinforce's. Longest first keeps the worker threads busy.
_SCENARIO_COST = {"obstacles": 1.6, "goal": 1.0, "terrain": 1.0}
_METHOD_COST = {"trpo": 1.3, "trpo_cauchy": 1.3, "ppo": 1.3, "ppo_cauchy": 1.3, "htron": 1.0, "reinforce": 1.0}


def default_jobs():
    """Sweeps run at once: 2 on 2 cores (faster than one at a time there: one program's
    physics overlaps the other's XLA work and compiles), at most 4."""
    return max(1, min(4, os.cpu_count() or 1))


def train_all(figure: str, quick: bool, methods=METHODS, scenarios=SCENARIOS, jobs=None):
    """Run (or resume) every (method, scenario) sweep of a figure. Returns {(m, s): SweepResult}.

    Each sweep is one jitted program (seeds vmapped); `jobs` of them run at once in threads,
    each C physics pool then gets cpu_count // jobs threads. Results do not depend on `jobs`.
    """
    import threading
    from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait

    from tqdm import tqdm

    from experiments.runner import run_sweep

    s = settings(quick)
    n_seeds = len(s["seeds"])
    jobs = jobs or default_jobs()
    if not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    physics_threads = max(1, (os.cpu_count() or 1) // jobs)
    runs = [(m, sc) for sc in scenarios for m in methods]
    order = sorted(runs, key=lambda r: -_SCENARIO_COST.get(r[1], 1.0) * _METHOD_COST.get(r[0], 1.0))
    bar = tqdm(total=len(runs) * s["num_updates"] * n_seeds, unit="ep",
               dynamic_ncols=True, file=sys.stderr, smoothing=0.1)
    lock, stop, running, rates = threading.Lock(), threading.Event(), [], {}

    def one(run):
        method, scenario = run
        spec = run_spec(method, scenario, sigma_for(method, figure), quick)
        seen = {"done": 0}
        name = f"{scenario}/{method}"

        def cb(done, total, steps_per_s):
            with lock:
                bar.update((done - seen["done"]) * n_seeds)
                seen["done"] = done
                rates[name] = steps_per_s
                bar.set_postfix(steps_s=f"{sum(rates[r] for r in running if r in rates):,.0f}")

        with lock:
            running.append(name)
            bar.set_description(" + ".join(running))
        try:
            result = run_sweep(spec, checkpoint_dir(), progress=cb, physics_threads=physics_threads,
                               should_stop=stop.is_set)
        finally:
            with lock:
                running.remove(name)
                rates.pop(name, None)
                bar.set_description(" + ".join(running))
        with lock:
            bar.update((spec.num_updates - seen["done"]) * n_seeds)  # runs restored from a checkpoint
        return result

    pool = ThreadPoolExecutor(max_workers=jobs, thread_name_prefix="sweep")
    futures = {run: pool.submit(one, run) for run in order}
    try:
        done, _ = wait(futures.values(), return_when=FIRST_EXCEPTION)
        for f in done:
            f.result()  # re-raise the first failure
        return {run: futures[run].result() for run in runs}
    except BaseException:
        stop.set()  # running sweeps stop after their current chunk (it is checkpointed)
        for f in futures.values():
            f.cancel()
        raise
    finally:
        pool.shutdown(wait=True)
        bar.close()


# ---- statistics ---------------------------------------------------------------------------
def smooth(x, window: int):
    """Trailing moving average along the last axis (window 1: none)."""
    if window <= 1:
        return x
    c = np.cumsum(np.pad(x, [(0, 0)] * (x.ndim - 1) + [(window, 0)]), axis=-1)
    n = np.minimum(np.arange(1, x.shape[-1] + 1), window)
    return (c[..., window:] - c[..., :-window]) / n


def mean_ci95(x):
    """Mean and 95% confidence half-width (Student t) over axis 0."""
    from scipy import stats

    n = x.shape[0]
    mean = x.mean(0)
    if n < 2:
        return mean, np.zeros_like(mean)
    half = stats.t.ppf(0.975, n - 1) * x.std(0, ddof=1) / math.sqrt(n)
    return mean, half


# ---- figure 2 / 3 -------------------------------------------------------------------------
CURVE_KEYS = ("return", "length", "success", "reached_goal", "steps_to_goal", "elevation_cost", "collisions", "flips")


def curves_csv(results, figure):
    buf = io.StringIO()
    w = csv.writer(buf)
    extra = sorted({k for r in results.values() for k in r.metrics if k.startswith("reward/")})
    w.writerow(["figure", "scenario", "method", "sigma", "seed", "episode", *CURVE_KEYS, *extra])
    for (method, scenario), r in results.items():
        for i, seed in enumerate(r.spec.seeds):
            for j, sigma in enumerate(r.spec.sigmas):
                per = {k: r.metrics[k][i, j].reshape(-1) for k in (*CURVE_KEYS, *extra) if k in r.metrics}
                for e in range(len(per["return"])):
                    w.writerow([figure, scenario, method, sigma, seed, e + 1,
                                *[f"{per[k][e]:.6g}" if k in per else "" for k in (*CURVE_KEYS, *extra)]])
    return buf.getvalue()


def plot_curves(results, figure, path, window=5):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from experiments.provenance import atomic_savefig

    fig, axes = plt.subplots(1, 3, figsize=(16, 4.6))
    for ax, scenario in zip(axes, SCENARIOS):
        for method in METHODS:
            if (method, scenario) not in results:
                continue
            r = results[(method, scenario)]
            ret = r.metrics["return"][:, 0].reshape(len(r.spec.seeds), -1)  # [seeds, episodes]
            mean, half = mean_ci95(smooth(ret, window))
            ep = np.arange(1, ret.shape[1] + 1)
            label = f"{LABELS[method]} (σ={r.spec.sigmas[0]:g})"
            lw = 2.4 if method == "htron" else 1.4
            ax.plot(ep, mean, color=COLORS[method], lw=lw, label=label)
            ax.fill_between(ep, mean - half, mean + half, color=COLORS[method], alpha=0.15, lw=0)
        ax.set_title(SCENARIO_TITLES[scenario])
        ax.set_xlabel("training episode (300 steps each)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(f"episode return (moving avg {window})")
    axes[-1].legend(loc="best", fontsize=8)
    n = len(next(iter(results.values())).spec.seeds)
    fig.suptitle(f"{'Fig. 2' if figure == 'fig2' else 'Fig. 3'} reproduction: mean and 95% CI over {n} seeds")
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)


def summary_rows(results, last=20):
    rows = []
    for (method, scenario), r in results.items():
        ret = r.metrics["return"][:, 0].reshape(len(r.spec.seeds), -1)
        succ = r.metrics["success"][:, 0].reshape(len(r.spec.seeds), -1)
        tail = ret[:, -last:].mean(1)
        m, h = mean_ci95(tail[:, None])
        rows.append(dict(scenario=scenario, method=method, sigma=r.spec.sigmas[0],
                         final_return_mean=float(m[0]), final_return_ci95=float(h[0]),
                         final_success_rate=float(succ[:, -last:].mean()),
                         train_wall_s=round(r.wall_time_s, 1)))
    return rows


def write_rows_csv(rows, path):
    from experiments.provenance import atomic_write_text

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(path, buf.getvalue())


def figure_curves(figure, quick, jobs=None):
    from experiments.provenance import atomic_write_json, atomic_write_text, manifest

    t0 = time.time()
    jobs = jobs or default_jobs()
    results = train_all(figure, quick, jobs=jobs)
    folder = out_dir(figure, quick)
    atomic_write_text(os.path.join(folder, "curves.csv"), curves_csv(results, figure))
    rows = summary_rows(results)
    write_rows_csv(rows, os.path.join(folder, "summary.csv"))
    plot_curves(results, figure, os.path.join(folder, f"{figure}.png"))
    s = settings(quick)
    spec = next(iter(results.values())).spec
    atomic_write_json(os.path.join(folder, "manifest.json"), manifest(
        config={"figure": figure, "quick": quick, "jobs": jobs, "methods": METHODS, "scenarios": SCENARIOS,
                "sigmas": {m: sigma_for(m, figure) for m in METHODS}, "num_updates": s["num_updates"],
                "episodes_per_update": 1, "episode_length": 300, "env_overrides": dict(spec.env_overrides),
                "run_keys": {f"{m}/{sc}": r.spec.key() for (m, sc), r in results.items()}},
        seeds=s["seeds"], wall_time_s=time.time() - t0,
        train_wall_time_s={f"{m}/{sc}": round(r.wall_time_s, 2) for (m, sc), r in results.items()},
        resumed_updates={f"{m}/{sc}": r.resumed_from for (m, sc), r in results.items()},
        outputs=["curves.csv", "summary.csv", f"{figure}.png"]))
    print_table(rows)
    print(f"wrote {folder}/ in {time.time() - t0:.0f} s")
    return results


def print_table(rows):
    keys = list(rows[0])
    print(" | ".join(keys))
    for r in rows:
        print(" | ".join(f"{r[k]:.3g}" if isinstance(r[k], float) else str(r[k]) for k in keys))


# ---- table 1 ------------------------------------------------------------------------------
def evaluate_learned(result, num_episodes_per_seed, sample: bool):
    """Episode metrics [seeds * episodes] of the trained policies of one sweep."""
    from experiments.runner import build
    from htron_jax.distributions import get_distribution
    from htron_jax.rollout import collect_episodes, episode_metrics, make_policy_fn

    env, config, trainer = build(result.spec)
    dist = get_distribution(config.distribution)
    sigma = jnp.float32(result.spec.sigmas[0])

    def one_seed(params, rng):
        policy = params["policy"]
        if sample:
            policy_fn = make_policy_fn(trainer.policy_network, dist, policy, sigma)
        else:
            def policy_fn(_, obs):
                zero = jnp.zeros(obs.shape[:-1])
                return trainer.policy_network.apply(policy, obs), zero, zero
        tr, final = collect_episodes(env, policy_fn, rng, num_episodes_per_seed, config.episode_length,
                                     config.action_bound)
        return episode_metrics(tr, final)

    params = jax.tree.map(lambda x: x[:, 0], result.params)
    rngs = jnp.stack([jax.random.PRNGKey(10_000 + s) for s in result.spec.seeds])
    out = jax.jit(jax.vmap(one_seed))(params, rngs)
    return {k: np.asarray(v).reshape(-1) for k, v in out.items()}


def table_row(scenario, method, m, **extra):
    succ = m["success"] > 0.5
    steps = m["steps_to_goal"][succ]
    return dict(scenario=scenario, method=method, episodes=int(len(m["success"])),
                success_rate_pct=round(100 * float(succ.mean()), 2),
                avg_trajectory_length_steps=round(float(steps.mean()), 1) if succ.any() else float("nan"),
                elevation_cost_m=round(float(np.mean(m["elevation_cost"])), 3),
                collision_rate_pct=round(100 * float(np.mean(m["collisions"] > 0)), 2),
                flip_rate_pct=round(100 * float(np.mean(m["flips"] > 0)), 2), **extra)


def evaluate_planners(scenario, n_episodes):
    try:
        from htron_jax.planners import evaluate_planner, make_planner
    except ImportError:
        return {}
    import envs

    env = envs.make(f"htron_{scenario}", backend="c")
    out = {}
    for name in ("dwa", "ego_graph"):
        act = make_planner(name, env)
        m = evaluate_planner(env, act, jax.random.PRNGKey(20_000), n_episodes, env.config.episode_length)
        out[name] = {k: np.asarray(v).reshape(-1) for k, v in m.items()}
    return out


def table1(quick, jobs=None):
    from experiments.provenance import atomic_write_json, atomic_write_text, manifest

    t0 = time.time()
    results = train_all("fig2", quick, jobs=jobs)
    s = settings(quick)
    rows = []
    for scenario in SCENARIOS:
        for method in METHODS:
            r = results[(method, scenario)]
            sampled = evaluate_learned(r, s["eval_episodes_per_seed"], sample=True)
            mean_act = evaluate_learned(r, s["eval_episodes_per_seed"], sample=False)
            rows.append(table_row(scenario, method, sampled,
                                  success_rate_mean_action_pct=round(100 * float(np.mean(mean_act["success"] > 0.5)), 2)))
        for name, m in evaluate_planners(scenario, len(s["seeds"]) * s["eval_episodes_per_seed"]).items():
            rows.append(table_row(scenario, name, m, success_rate_mean_action_pct=float("nan")))
    folder = out_dir("table1", quick)
    write_rows_csv(rows, os.path.join(folder, "table1.csv"))
    atomic_write_text(os.path.join(folder, "table1.md"), table_markdown(rows))
    atomic_write_json(os.path.join(folder, "manifest.json"), manifest(
        config={"target": "table1", "quick": quick, "policies_from": "fig2 sweeps (sigma 0.25)",
                "episodes_per_seed": s["eval_episodes_per_seed"], "eval_seeds": "PRNGKey(10000 + seed)",
                "success": "goal reached (d <= 1 m) with no collision and no flip",
                "avg_trajectory_length": "steps to first reach the goal, over successful episodes",
                "elevation_cost": "||dz|| of the robot over the episode (paper section 5.2)",
                "columns": "success_rate_pct etc. with actions sampled from the policy (as in training); "
                           "success_rate_mean_action_pct with the deterministic mean action"},
        seeds=s["seeds"], wall_time_s=time.time() - t0, outputs=["table1.csv", "table1.md"]))
    print(table_markdown(rows))
    return rows


def table_markdown(rows):
    lines = ["| Scenario | Algorithm | Success rate (%) ↑ | Avg. trajectory length (steps) ↓ | Elevation cost (m) ↓ | "
             "Success, mean action (%) | Episodes |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        length = "–" if math.isnan(r["avg_trajectory_length_steps"]) else f"{r['avg_trajectory_length_steps']:.0f}"
        mean_act = "–" if math.isnan(r["success_rate_mean_action_pct"]) else f"{r['success_rate_mean_action_pct']:.1f}"
        lines.append(f"| {r['scenario']} | {LABELS[r['method']]} | {r['success_rate_pct']:.1f} | {length} | "
                     f"{r['elevation_cost_m']:.3f} | {mean_act} | {r['episodes']} |")
    return "\n".join(lines) + "\n"


# ---- figure 1: reward surfaces ------------------------------------------------------------
def fig1(quick):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from envs.config import NavConfig
    from envs.nav_env import reward_terms
    from experiments.provenance import atomic_savefig, atomic_write_json, manifest

    t0 = time.time()
    d0 = 20.0
    d = jnp.linspace(0.0, 25.0, 500)
    alpha = jnp.linspace(-math.pi, math.pi, 400)
    scan = jnp.linspace(0.0, 10.0, 400)
    cfg1 = NavConfig(scenario="goal").validate()
    cfg2 = NavConfig(scenario="obstacles").validate()
    total = lambda t: sum(t.values())  # noqa: E731
    r1 = jax.vmap(lambda a: jax.vmap(lambda dd: total(reward_terms(cfg1, dd, d0, a, 10.0, 0.0, 0.0)))(d))(alpha)
    r2 = jax.vmap(lambda s: jax.vmap(lambda dd: total(reward_terms(cfg2, dd, d0, 0.0, s, 0.0, 0.0)))(d))(scan)
    fig = plt.figure(figsize=(13, 5))
    for k, (r, y, ylabel, title) in enumerate([
        (r1, alpha, "alpha_goal (rad)", "(a) r_heading + r_dist over d_goal x alpha_goal"),
        (r2, scan, "min D_obs (m)", "(b) r_heading + r_dist + r_obs over d_goal x min D_obs (alpha = 0)"),
    ]):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        D, Y = np.meshgrid(np.asarray(d), np.asarray(y))
        ax.plot_surface(D, Y, np.asarray(r), cmap="viridis", rstride=4, cstride=4, linewidth=0)
        ax.set_xlabel("d_goal (m)")
        ax.set_ylabel(ylabel)
        ax.set_zlabel("reward")
        ax.set_title(title, fontsize=9)
    fig.suptitle(f"Fig. 1 reproduction: sparse reward surfaces (d0 = {d0:g} m, beta_g = {cfg1.beta_goal:g}, "
                 f"sigma_g = {cfg1.sigma_goal:g} d0, d_collision = {cfg2.d_collision:g} m)")
    folder = out_dir("fig1", False)
    atomic_savefig(fig, os.path.join(folder, "fig1.png"), dpi=110)
    plt.close(fig)
    atomic_write_json(os.path.join(folder, "manifest.json"), manifest(
        config={"target": "fig1", "d0": d0, "env_config": "NavConfig defaults"}, seeds=[],
        wall_time_s=time.time() - t0, outputs=["fig1.png"]))
    print(f"wrote {folder}/fig1.png")


# ---- figure 4: trajectories ---------------------------------------------------------------
def trajectory(env, act_from_state, rng, steps):
    """xy of one episode (frozen after done) under a state -> action function."""
    state = env.reset(rng)

    def body(carry, _):
        s, ended = carry
        n = env.step(s, act_from_state(s))
        n = jax.tree.map(lambda a, b: jnp.where(ended, a, b), s, n)
        return (n, ended | (n.done > 0)), (n.pipeline_state.qpos[:2], ended)

    _, (xy, ended) = jax.lax.scan(body, (state, jnp.array(False)), None, steps)
    return state, xy, ended


def fig4(quick, jobs=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from experiments.provenance import atomic_savefig, atomic_write_json, manifest
    from experiments.runner import build

    t0 = time.time()
    results = train_all("fig2", quick, jobs=jobs)
    fig, axes = plt.subplots(1, 3, figsize=(18, 6))
    rng = jax.random.PRNGKey(30_000)
    for ax, scenario in zip(axes, SCENARIOS):
        env = None
        paths = {}
        for method in METHODS:
            r = results[(method, scenario)]
            env, config, trainer = build(r.spec)
            policy = jax.tree.map(lambda x: x[0, 0], r.params["policy"])
            act = lambda s, p=policy, net=trainer.policy_network: jnp.clip(net.apply(p, s.obs), -1, 1)  # noqa: E731
            state, xy, ended = jax.jit(lambda k: trajectory(env, act, k, config.episode_length))(rng)
            paths[method] = np.asarray(xy)[~np.asarray(ended)]
        try:
            from htron_jax.planners import make_planner

            for name in ("dwa", "ego_graph"):
                act = make_planner(name, env)
                _, xy, ended = jax.jit(lambda k: trajectory(env, act, k, env.config.episode_length))(rng)
                paths[name] = np.asarray(xy)[~np.asarray(ended)]
        except ImportError:
            pass
        half = env.hfield.half_x
        start, goal = np.array(env.config.start), np.array(env.config.goal)
        lo = np.minimum(start, goal) - 12
        hi = np.maximum(start, goal) + 12
        im = ax.imshow(np.asarray(env.heights), origin="lower", extent=(-half, half, -half, half), cmap="terrain")
        fig.colorbar(im, ax=ax, fraction=0.046, label="elevation (m)")
        state0 = env.reset(rng)
        obst = jax.tree.map(np.asarray, state0.info["obstacles"])
        for (x, y), rad in zip(obst["tree_xy"], obst["tree_r"]):
            ax.add_patch(plt.Circle((x, y), rad, color="darkgreen"))
        for a, b in zip(obst["wall_a"], obst["wall_b"]):
            ax.plot([a[0], b[0]], [a[1], b[1]], color="saddlebrown", lw=3)
        for name, xy in paths.items():
            ax.plot(xy[:, 0], xy[:, 1], color=COLORS[name], lw=2.2 if name == "htron" else 1.3, label=LABELS[name])
        ax.plot(*start, "o", color="white", mec="k", ms=10, label="start")
        ax.plot(*goal, "*", color="gold", mec="k", ms=16, label="goal")
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_title(SCENARIO_TITLES[scenario] + " (seed-0 policies, mean action)")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    axes[-1].legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    folder = out_dir("fig4", quick)
    atomic_savefig(fig, os.path.join(folder, "fig4.png"), dpi=110)
    plt.close(fig)
    atomic_write_json(os.path.join(folder, "manifest.json"), manifest(
        config={"target": "fig4", "quick": quick, "policies_from": "fig2 sweeps, seed 0", "episode_rng": 30000},
        seeds=[0], wall_time_s=time.time() - t0, outputs=["fig4.png"]))
    print(f"wrote {folder}/fig4.png")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("target", choices=["fig1", "fig2", "fig3", "table1", "fig4"])
    parser.add_argument("--quick", action="store_true",
                        help="2 seeds x 15 episodes per run (fig2: 154 s measured on 2 cores): a first look, not the paper's setup")
    parser.add_argument("--jobs", type=int, default=None,
                        help=f"training sweeps run at once (default {default_jobs()} here: min(4, CPU count)); "
                             "results do not depend on it")
    args = parser.parse_args(argv)
    if args.jobs is not None and args.jobs < 1:
        parser.error(f"--jobs must be >= 1, got {args.jobs}")
    if args.target in ("fig2", "fig3"):
        figure_curves(args.target, args.quick, args.jobs)
    elif args.target == "table1":
        table1(args.quick, args.jobs)
    elif args.target == "fig1":
        fig1(args.quick)
    else:
        fig4(args.quick, args.jobs)


if __name__ == "__main__":
    main()

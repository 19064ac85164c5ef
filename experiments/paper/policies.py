"""Fig. 2's trained policies, committed beside its curves (`policies.npz`), so that Table 1 and
Fig. 4 evaluate them on a fresh machine without training Fig. 2 again, and a user can load one.

    from experiments.paper.policies import load_policy
    act, spec = load_policy("results/calibrated/fig2", "htron", "goal", seed=0)
    action = act(obs, rng)          # the policy contract: obs [n, obs_size] -> action [n, 2]

What is stored: each run's `policy_params` (make_policy's input: no value network, no replay
buffer, no optimiser state), float32 and compressed, per (method, scenario) with leaves
[seeds, sigmas, ...], the seconds its program trained and, for a method that counts its own,
its gradient-step counter (Table 1 reports both). A run is
loaded only under today's key: the manifest's run key must equal the key today's spec and code
give, so a policy of other code or another config is never evaluated as Fig. 2's.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from types import SimpleNamespace

import jax
import numpy as np

from experiments.common.budget import GRAD_STEPS_KEY
from experiments.common.provenance import atomic_write_bytes

FILE = "policies.npz"


def _paths(tree) -> list:
    return [jax.tree_util.keystr(path) for path, _ in jax.tree_util.tree_flatten_with_path(tree)[0]]


def save(folder, results) -> str:
    """Write `results` {(method, scenario): SweepResult}'s policies to folder/policies.npz."""
    arrays = {}
    for (method, scenario), r in results.items():
        leaves = jax.tree.leaves(r.policy)
        arrays[f"{method}/{scenario}/paths"] = np.array(json.dumps(_paths(r.policy)))
        arrays[f"{method}/{scenario}/wall_time_s"] = np.array(float(r.wall_time_s))
        if GRAD_STEPS_KEY in r.metrics:  # a method that counts its own gradient steps (Table 1 reports them)
            arrays[f"{method}/{scenario}/{GRAD_STEPS_KEY}"] = np.asarray(r.metrics[GRAD_STEPS_KEY])
        for i, leaf in enumerate(leaves):
            arrays[f"{method}/{scenario}/{i:03d}"] = np.asarray(leaf)
    path = os.path.join(folder, FILE)
    atomic_write_bytes(path, npz_bytes(arrays))
    return path


def npz_bytes(arrays: dict) -> bytes:
    """np.savez_compressed's format with every entry dated 1980-01-01, so the same arrays give the
    same bytes (np.savez stamps the time of writing: a re-run would never be byte-identical)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, value in arrays.items():
            entry = io.BytesIO()
            np.lib.format.write_array(entry, np.asanyarray(value), allow_pickle=False)
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type, info.external_attr = zipfile.ZIP_DEFLATED, 0o644 << 16
            zf.writestr(info, entry.getvalue())
    return buf.getvalue()


def _template(spec, env=None):
    """The policy_params tree of one run of `spec` (shapes only), and its trainer."""
    from experiments.sweeps.runner import build

    _, _, trainer = build(spec, env)
    shapes = jax.eval_shape(lambda key: trainer.algorithm.policy_params(trainer.init(key, spec.sigmas[0])),
                            jax.random.PRNGKey(0))
    return shapes, trainer


def load_runs(folder, specs, env=None) -> dict:
    """{(method, scenario): a run with `spec`, `policy` (leaves [seeds, sigmas, ...]), its `trainer`,
    `wall_time_s` and `metrics` (the gradient-step counter only)} for each spec of `specs`, from
    folder/policies.npz; None when the folder has no
    policies or its manifest names another key for any spec (other code or config: train instead)."""
    path, manifest = os.path.join(folder, FILE), os.path.join(folder, "manifest.json")
    if not (os.path.exists(path) and os.path.exists(manifest)):
        return None
    with open(manifest) as f:
        keys = json.load(f)["config"]["run_keys"]
    if any(keys.get(f"{s.method}/{s.scenario}") != s.key() for s in specs):
        return None
    out = {}
    with np.load(path) as data:
        for spec in specs:
            name = f"{spec.method}/{spec.scenario}"
            shapes, trainer = _template(spec, env)
            stored = json.loads(str(data[f"{name}/paths"]))
            if stored != _paths(shapes):
                raise ValueError(f"{path}: {name}'s stored policy has leaves {stored}, today's network {_paths(shapes)}")
            leaves = [data[f"{name}/{i:03d}"] for i in range(len(stored))]
            for leaf, shape in zip(leaves, jax.tree.leaves(shapes)):
                if leaf.shape != (*spec.batch_shape, *shape.shape):
                    raise ValueError(f"{path}: {name} leaf of shape {leaf.shape}, today's run "
                                     f"{(*spec.batch_shape, *shape.shape)}")
            policy = jax.tree.unflatten(jax.tree.structure(shapes), leaves)
            counted = f"{name}/{GRAD_STEPS_KEY}"
            out[(spec.method, spec.scenario)] = SimpleNamespace(
                spec=spec, policy=policy, trainer=trainer, wall_time_s=float(data[f"{name}/wall_time_s"]),
                metrics={GRAD_STEPS_KEY: data[counted]} if counted in data.files else {})
    return out


def load_policy(folder, method, scenario, seed=0, deterministic=True, preset="calibrated", quick=False):
    """(act(obs, rng) -> action, spec) of one committed Fig. 2 policy: `seed`'s run of `method` in
    `scenario` (the first sigma), acting by its mean (`deterministic`) or sampling as in training."""
    from experiments.paper.settings import run_spec, sigma_for

    spec = run_spec(method, scenario, sigma_for(method, "fig2"), quick, preset)
    runs = load_runs(folder, [spec])
    if runs is None:
        raise ValueError(f"{folder}: no {FILE} for today's {method}/{scenario} run (key {spec.key()}); "
                         "make reproduce-fig2 writes it")
    if seed not in spec.seeds:
        raise ValueError(f"seed must be one of {list(spec.seeds)}, got {seed!r}")
    run = runs[(method, scenario)]
    params = jax.tree.map(lambda x: x[spec.seeds.index(seed), 0], run.policy)
    return run.trainer.algorithm.make_policy(params, deterministic), spec


def fig2_runs(quick, jobs=None, preset="literal", backend="c", with_added=False, engine_fn=None):
    """({(method, scenario): run}, where they came from) of Fig. 2's policies for Table 1 and
    Fig. 4: its committed policies.npz when it holds today's runs, else train_all (which loads
    finished runs from results/checkpoints and trains the others)."""
    from experiments.paper.settings import FIGURES, figure_methods, out_dir, run_spec, sigma_for, target_name
    from experiments.paper.train_all import train_all

    folder = out_dir(target_name("fig2", with_added), quick, preset, backend)
    specs = [run_spec(m, sc, sigma_for(m, "fig2"), quick, preset, FIGURES["fig2"][1], backend)
             for sc in FIGURES["fig2"][0] for m in figure_methods("fig2", with_added)]
    runs = load_runs(folder, specs)
    if runs is not None:
        return runs, os.path.join(folder, FILE)
    results = train_all("fig2", quick, jobs=jobs, preset=preset, backend=backend, engine_fn=engine_fn,
                        with_added=with_added)
    return results, "the fig2 sweeps (sigma 0.25): trained, or loaded from results/checkpoints"

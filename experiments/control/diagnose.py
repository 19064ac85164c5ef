"""Why HTRON at sigma 0.25 finds the PMC's global goal but rarely learns to go there (s0 = 2, delta 20).

    python -m experiments.control.diagnose     # results/control/diagnosis/ (~3 min on 2 cores)

Runs the protocol's cell (defaults, 1,000 episodes, seeds 0-19) and labelled ABLATIONS, not the
paper's method: no gradient clip (phi = 1e9), lr 1e-2, HTRON with a Gaussian head, Reinforce with
a Cauchy head. Per variant: global-goal episodes in training, last-20 rates, and the gradient's
inf-norm BEFORE the phi clip on global-goal, local-goal and other episodes.
"""

from __future__ import annotations

import argparse
import os
import time

import jax
import jax.numpy as jnp
import numpy as np

import envs
from experiments import control as protocol
from experiments.common.provenance import (add_allow_dirty_argument, atomic_write_csv, atomic_write_json, manifest,
                                           refuse_dirty_tree)
from htron_jax import make_config, make_trainer

VARIANTS = (  # (label, method, config overrides)
    ("htron (protocol)", "htron", {}),
    ("ABLATION htron, no clip (phi=1e9)", "htron", {"grad_clip": 1e9}),
    ("ABLATION htron, lr 1e-2", "htron", {"learning_rate": 1e-2}),
    ("ABLATION htron, Gaussian head", "htron", {"distribution": "gaussian"}),
    ("ABLATION reinforce, Cauchy head", "reinforce", {"distribution": "cauchy"}),
    ("reinforce (protocol)", "reinforce", {}),
)
START, SIGMA, DELTA = 2.0, 0.25, 20.0


def diagnose(env, method, overrides, seeds, num_updates):
    trainer = make_trainer(env, make_config(method, num_updates=num_updates, action_bound=DELTA, **overrides))

    def one(rng):
        _, m = trainer.run(trainer.init(rng, SIGMA), num_updates)
        return m["reached_global"][:, 0] > 0, m["reached_local"][:, 0] > 0, m["train/grad_inf_norm"][:, 0]

    glob, loc, grad = map(np.asarray, jax.jit(jax.vmap(one))(jnp.stack([jax.random.PRNGKey(s) for s in seeds])))
    median = lambda x: round(float(np.median(x)), 3) if x.size else ""  # noqa: E731
    return {"global_episodes": int(glob.sum()), "seeds_ever_global": int(glob.any(1).sum()),
            "last20_global_rate": round(float(glob[:, -20:].mean()), 4),
            "last20_local_rate": round(float(loc[:, -20:].mean()), 4),
            "grad_inf_norm_global_eps": median(grad[glob]), "grad_inf_norm_local_eps": median(grad[loc]),
            "grad_inf_norm_other_eps": median(grad[~glob & ~loc])}


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m experiments.control.diagnose", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default=os.path.join("results", "control", "diagnosis"))
    args = add_allow_dirty_argument(p).parse_args(argv)
    refuse_dirty_tree(args.allow_dirty, args.out)
    env = envs.make("pathological_mountain_car", action_bound=DELTA, start_low=START, start_high=START)
    t0, rows = time.time(), []
    for label, method, overrides in VARIANTS:
        rows.append({"variant": label, **diagnose(env, method, overrides, protocol.SEEDS, protocol.NUM_UPDATES)})
        print(rows[-1], flush=True)
    os.makedirs(args.out, exist_ok=True)
    atomic_write_csv(os.path.join(args.out, "diagnosis.csv"), rows)
    atomic_write_json(os.path.join(args.out, "manifest.json"), manifest(
        config={"target": "control-diagnosis", "start": START, "sigma": SIGMA, "delta": DELTA,
                "num_updates": protocol.NUM_UPDATES, "variants": [[v[0], v[1], v[2]] for v in VARIANTS]},
        seeds=protocol.SEEDS, wall_time_s=time.time() - t0, outputs=["diagnosis.csv"]))


if __name__ == "__main__":
    main()

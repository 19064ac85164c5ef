"""Mechanism: what a heavy-tailed head changes BEFORE any learning.

    python -m experiments.mechanism            # results/mechanism/ (make reproduce-mechanism)
    python -m experiments.mechanism --quick    # a smoke test under results/quick/mechanism/

HTRON's claim is that Cauchy exploration reaches the sparse rewards (the halfway bump and the
goal) that Gaussian exploration does not. Before asking whether learning uses them, this
measures whether the untrained policy even gets there. The protocol, fixed before the full run:
- policy: the calibrated preset's INITIAL network (its `network_init`), built by the trainers
  themselves (`make_trainer(env, make_config(method, ...))`, `trainer.init(PRNGKey(seed),
  sigma)`: the initial network of training seed `seed`) and acted with the trainers' own act
  (`trainer.algorithm.act`), actions projected to the action bound by the project's rollout;
- heads: Cauchy (HTRON's config) and Gaussian (Reinforce's config), sigma in SIGMAS. Both
  configs build the same network from the same seed, so the head is the only difference;
- scenarios goal, obstacles, terrain (`envs.make(f"htron_{s}", preset="calibrated",
  backend="c")`, 300-step episodes);
- INIT_SEEDS networks x EPISODES // len(INIT_SEEDS) episodes each per (scenario, head, sigma);
  init seed s's episodes are the resets of `experiments.paper.table1.eval_key(s)` (PRNGKey(10000
  + s)), the same layouts and the same step keys for every head and sigma;
- read-outs: progress along the goal direction, d0 - min_t d_goal and d0 - final d_goal (metres
  and fraction of d0: mean, median, 90th percentile, max); rates of reaching the halfway bump and
  the goal with 95% Wilson intervals over the pooled episodes; the fraction of action
  coordinates at the bound (|a| >= 1), linear and angular.

Time: each scenario is one compiled program stepping 4 groups x 8 x 125 = 4,000 episodes of
300 steps (1.2 M env steps); results/mechanism/mechanism.json records the wall time of the
committed run (about 4 minutes on 2 cores).
"""

HEADS = {"cauchy": "htron", "gaussian": "reinforce"}  # head -> the method whose trainer builds it
SIGMAS = (0.25, 0.5)
SCENARIOS = ("goal", "obstacles", "terrain")
INIT_SEEDS = tuple(range(8))
EPISODES = 1000  # per (scenario, head, sigma), split evenly over INIT_SEEDS
PRESET = "calibrated"

"""Positive control: this project's unchanged HTRON and Gaussian Reinforce on the lineage's
Pathological Mountain Car (`envs.mountain_car`, Bedi et al. 2106.08414).

    python -m experiments.control            # the full grid (make reproduce-control)
    python -m experiments.control --quick    # a smoke test under results/quick/control

The protocol, fixed before any full run and chosen without looking at which method wins:
- methods: `htron` (Cauchy, Eq. 7, clipped Adam) and `reinforce` (Gaussian), every
  hyperparameter the trainers' default (`make_config(method)`: lr 1e-3, gamma 0.99, phi 1,
  one episode per update, 64x64 tanh MLP);
- budget: NUM_UPDATES = 1000 one-episode updates (10x the trainers' default `num_updates`),
  also read at the HTRON paper's own budget, PAPER_BUDGET = 120 episodes (its Fig. 2);
- grid: delta (the rollout's projection onto ||a||_inf <= delta) in DELTAS, which brackets the
  PMC paper's action range [-20, 20] (delta = 20); sigma in SIGMAS (0.25: the HTRON paper's);
- seeds 0-19, every cell the same seeds (common random numbers);
- read-outs per cell: fraction of seeds that ever reach the global (500) goal, and the global-
  goal rate over each seed's last 20 episodes, with 95% Wilson intervals; the same for the
  local (10) goal.
"""

METHODS = ("htron", "reinforce")
DELTAS = (1.0, 3.0, 10.0, 20.0, 50.0)
SIGMAS = (0.25, 1.0, 4.0)
SEEDS = tuple(range(20))
NUM_UPDATES = 1000
PAPER_BUDGET = 120  # episodes: the HTRON paper's Fig. 2 budget (experiments/paper.py FULL)
LAST_EPISODES = 20
CHUNK_UPDATES = 100

"""The learning ablation (protocol amendment 9 in results/study/protocol.md, committed before
any of its runs; its read-outs' statistics: amendment 10). ABLATIONS, not the paper's method.

    python -m experiments.ablation            # results/ablation/ (make reproduce-ablation)
    python -m experiments.ablation --quick    # a smoke test under results/quick/ablation/
    python -m experiments.ablation --readout-only  # re-read results/ablation/per_seed.csv, train nothing

Does HTRON (or Reinforce) fail in our goal scene because a one-episode REINFORCE estimate is
too noisy to use what exploration finds? The same estimators are trained with a per-episode
return normalisation (the baseline common REINFORCE implementations use) and with 10 episodes
per update, at equal total episodes (1200, the 10x budget, read at 120 / 360 / 1200). The
paper's variant is trained beside them, on the same seeds, as the reference.

cells.py names the two joint programs (one per number of updates), readout.py turns their
per-seed numbers into differences with Welch intervals and a Holm reading, __main__.py trains
and writes.
"""

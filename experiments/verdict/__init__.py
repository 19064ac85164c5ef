"""The verdict at 20 seeds across readings (protocol amendments 8 and 10 in
results/study/protocol.md, each committed before the runs or read-outs it governs).

cells.py names the runs that decide the verdict (Fig. 2 in the calibrated preset, goal reaching
in two other readings that passed R4, and the goal budget axis), readout.py turns their
per-seed numbers into differences with Welch intervals and a family-wise (Holm) reading, and
__main__.py trains and writes results/verdict/ (--readout-only: re-reads per_seed.csv instead).
Nothing here is tuned or selected: every run keeps the calibrated preset's learning rates,
sigma 0.25 and 300-step episodes.
"""

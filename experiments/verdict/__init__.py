"""The verdict at 20 seeds across readings (issue 18 part 3; protocol amendment 8 in
results/study/protocol.md, committed before any of these runs).

cells.py names the runs that decide the verdict (Fig. 2 in the calibrated preset, goal reaching
in two other readings that passed R4, and the goal budget axis), readout.py turns their
per-seed numbers into differences with Welch intervals, and __main__.py trains and writes
results/verdict/. Nothing here is tuned or selected: every run keeps the calibrated preset's
learning rates, sigma 0.25 and 300-step episodes.
"""

"""Benchmarks, one make target each, results under results/: `make bench-env` (env.py: env steps/s
per backend), `make bench-train` (train.py: training throughput), `make bench-reproduce`
(reproduce.py: the reproduction's wall times), `make bench-physics` (physics.py: robot models on
MJX and C) and `make bench-engines` (engines.py: the paper's numbers on either engine). The other
modules are their parts."""

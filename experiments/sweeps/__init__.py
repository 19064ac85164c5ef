"""The sweep engine: chunked, resumable, vmapped training programs (runner, joint), the sweep
CLI (`python -m experiments.sweeps`), several commands trained together (many) and the thread
pool that runs programs side by side, and the one cost model that orders them (schedule). Imports
envs, htron_jax and experiments.common, never the experiments built on it (paper, verdict, study, ...)."""

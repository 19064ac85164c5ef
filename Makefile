# Every target creates/uses the project's virtualenv by itself: a fresh clone needs only `make <target>`.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
export PYTHONHASHSEED := 0
# BACKEND=mjx runs every training or evaluation target on MJX (default: the C engine, which made
# every committed result); its results go under results/mjx/ (docs/reproducing.md, "On a GPU").
BACKEND_ARG = $(if $(BACKEND),--backend $(BACKEND),)
# Every target that writes under results/ refuses to start on uncommitted code (envs/, htron_jax/,
# experiments/, pyproject.toml); ALLOW_DIRTY=1 passes --allow-dirty, which its manifest records
# (allow_dirty: true). QUICK=1 runs (results/quick/, never committed) are not refused.
DIRTY_ARG = $(if $(ALLOW_DIRTY),--allow-dirty,)
# WITH_ADDED=1 adds the methods that joined through protocol amendments (SAC) to reproduce-fig2 and
# reproduce-table1, beside the paper's six: results/<preset>/fig2_with_sac/ and table1_with_sac/.
ADDED_ARG = $(if $(WITH_ADDED),--with-added,)

.PHONY: venv test test-all sweep study study-tune-added bench bench-env bench-train bench-reproduce bench-physics bench-engines bench-joint bench-lidar bench-cluster bench-gpu bench-compile bench-sac bench-fig2-speed bench-test reproduce-fig1 \
        reproduce-fig2 reproduce-fig3 reproduce-fig4 reproduce-table1 reproduce-budget reproduce-control reproduce-mechanism reproduce-ablation reproduce-mechanism-all reproduce-verdict reproduce-sigma \
        reproduce-all reproduce-status clean

# SCHEDULER=tcp://host:8786 runs every training program of these targets as a task on that Dask
# cluster (docs/cluster.md); without it they train in this process.
CLUSTER_TARGETS := sweep study reproduce-fig2 reproduce-fig3 reproduce-fig4 reproduce-table1 reproduce-budget \
                   reproduce-ablation reproduce-verdict reproduce-mechanism reproduce-control
ifneq ($(SCHEDULER),)
$(CLUSTER_TARGETS): export DASK_SCHEDULER_ADDRESS = $(SCHEDULER)
endif

venv: $(STAMP)
$(STAMP): pyproject.toml
	test -x $(VPY) || $(PY) -m venv $(VENV)
	$(VPY) -m pip install -q --upgrade pip
	$(VPY) -m pip install -q -e '.[test]'
	touch $(STAMP)

# Two workers (both cores: the suite is compile-bound, and XLA compiles on one thread), one
# test file per worker so module fixtures compile once. XLA's backend (LLVM) optimisation is
# off: it halves most compiles and the suite compares numbers only within itself, never with
# results made at full optimisation (README, Tests). Each program is code-generated as one LLVM
# module (split count 1): the default splits it for a parallel codegen that two workers on two
# cores cannot use (~10 % of the suite). test-all compiles as users do. A --quick run of
# experiments.paper compiles the same way (experiments/common/cli.py's QUICK_XLA_FLAGS; a test checks they agree).
TEST_XLA_FLAGS := $(strip $(XLA_FLAGS) --xla_backend_optimization_level=0 --xla_cpu_parallel_codegen_split_count=1)
# --durations: each run lists its slowest tests, so a slower suite says where the time went.
test: $(STAMP)
	XLA_FLAGS="$(TEST_XLA_FLAGS)" $(VPY) -m pytest -q -m "not slow" -n 2 --dist loadfile --durations=20 tests

# Everything, compiled as users compile (full optimisation), on two workers as make test.
test-all: $(STAMP)
	$(VPY) -m pytest -q -n 2 --dist loadfile tests

# Any grid of methods x scenarios x seeds x sigmas x config fields; defaults: the calibrated preset
# (its env options and tuned learning rates, as reproduce-*), the C backend, seeds 0-5. E.g.
#   make sweep ARGS="--methods htron reinforce --seeds 0-19 --algo learning_rate=1e-3,1e-2"
# (tuple values: ARGS="--env 'goal_xy=8,4;0,0'" or with '/' instead of ';')
sweep: $(STAMP)
	$(VPY) -m experiments.sweeps $(BACKEND_ARG) $(ARGS) $(DIRTY_ARG)

# The interpretation study of results/study/protocol.md (QUICK=1: a smoke test under results/quick/study).
study: $(STAMP)
	$(VPY) -m experiments.study all $(if $(QUICK),--quick,) $(BACKEND_ARG) $(DIRTY_ARG)

# The same tuning rule for the methods that are not the paper's (SAC; protocol amendment 13).
study-tune-added: $(STAMP)
	$(VPY) -m experiments.study tune-added $(if $(QUICK),--quick,) $(BACKEND_ARG) $(DIRTY_ARG)

# Rewrites the tables of README.md and docs/ from the committed results (--check: compare only).
.PHONY: docs
docs: $(STAMP)
	$(VPY) -m experiments.docs $(if $(CHECK),--check,)

bench: bench-env bench-train bench-reproduce

bench-env: $(STAMP)
	timeout 1500 $(VPY) -m experiments.bench.env $(DIRTY_ARG)

bench-train: $(STAMP)
	timeout 1500 $(VPY) -m experiments.bench.train $(DIRTY_ARG)

# MJX vs C agreement, convergence, parking, paper checks and cost: robot v2 beside robot v1 (wheel friction).
bench-physics: $(STAMP)
	timeout 1800 $(VPY) -m experiments.bench.physics $(DIRTY_ARG)

# The same numbers on either engine: Table 1's planner rows and PPO/HTRON goal curves, C vs MJX.
bench-engines: $(STAMP)
	timeout 1800 $(VPY) -m experiments.bench.engines $(DIRTY_ARG)

# Collects the wall times that reproduce-fig2/-fig3 (QUICK=1 too) wrote in their manifests.
# Six separate programs vs one joint program per scenario, side by side (results/bench/joint.json).
bench-joint: $(STAMP)
	timeout 1800 $(VPY) -m experiments.bench.joint $(DIRTY_ARG)

# Where an obstacle-scene env step spends its time, piece by piece (results/bench/lidar.json);
# ARGS="--baseline-rev main" times envs/lidar.py at another revision beside it.
bench-lidar: $(STAMP)
	timeout 1800 $(VPY) -m experiments.bench.lidar $(ARGS) $(DIRTY_ARG)

# The portable compile (no FMA) against XLA's native one: the Fig. 2 joint programs side by side
# (results/bench/compile.json; experiments/common/portable_compile.py).
bench-compile: $(STAMP)
	timeout 1800 $(VPY) -m experiments.bench.compile $(ARGS) $(DIRTY_ARG)

# MJX on an accelerator: env steps/s at 1k-16k parallel envs and the Fig. 2 programs (results/bench/gpu.json);
# without one (jax.default_backend() == "cpu") it says so, writes nothing and exits 0.
bench-gpu: $(STAMP)
	timeout 1800 $(VPY) -m experiments.bench.gpu $(ARGS) $(DIRTY_ARG)

# The Dask cluster engine vs the in-process one: 4 equal programs on 1 worker x 1 CPU, 2 workers
# x 1 CPU and in-process (results/bench/cluster.json; docs/cluster.md).
bench-cluster: $(STAMP)
	timeout 1500 $(VPY) -m experiments.bench.cluster $(ARGS) $(DIRTY_ARG)

# Our SAC vs Brax's SAC on the calibrated goal scene: learning curves at the same budget, seeds and
# evaluator, and both trainers' speed (results/bench/sac.json); ARGS="--smoke --out /tmp/sac.json" is a tiny run.
bench-sac: $(STAMP)
	timeout 10800 $(VPY) -m experiments.bench.sac $(ARGS) $(DIRTY_ARG)

# `make reproduce-fig2` from a fresh clone: the code before the portable compile, then today's code with its programs as threads,
# in worker processes (the default) and in pinned worker processes (results/bench/fig2_speed.json).
bench-fig2-speed: $(STAMP)
	timeout 10800 $(VPY) -m experiments.bench.fig2_speed $(ARGS) $(DIRTY_ARG)

# `make test` from fresh clones, today's and the baseline's side by side: results/bench/make_test.json
bench-test: $(STAMP)
	timeout 7200 $(VPY) -m experiments.bench.make_test $(ARGS) $(DIRTY_ARG)

bench-reproduce: $(STAMP)
	$(VPY) -m experiments.bench.reproduce $(DIRTY_ARG)

reproduce-fig2: $(STAMP)
	$(VPY) -m experiments.paper fig2 $(if $(QUICK),--quick,) $(if $(PRESET),--preset $(PRESET),) $(BACKEND_ARG) $(ADDED_ARG) $(DIRTY_ARG)

reproduce-fig3: $(STAMP)
	$(VPY) -m experiments.paper fig3 $(if $(QUICK),--quick,) $(if $(PRESET),--preset $(PRESET),) $(BACKEND_ARG) $(DIRTY_ARG)

reproduce-table1: $(STAMP)
	$(VPY) -m experiments.paper table1 $(if $(QUICK),--quick,) $(if $(PRESET),--preset $(PRESET),) $(BACKEND_ARG) $(ADDED_ARG) $(DIRTY_ARG)

reproduce-fig1: $(STAMP)
	$(VPY) -m experiments.paper fig1 $(DIRTY_ARG)

reproduce-fig4: $(STAMP)
	$(VPY) -m experiments.paper fig4 $(if $(QUICK),--quick,) $(if $(PRESET),--preset $(PRESET),) $(BACKEND_ARG) $(DIRTY_ARG)

# Not in the paper: Fig. 2's goal-reaching runs at 10x the budget (~20 min on 2 cores).
reproduce-budget: $(STAMP)
	$(VPY) -m experiments.paper budget $(if $(QUICK),--quick,) $(if $(PRESET),--preset $(PRESET),) $(BACKEND_ARG) $(DIRTY_ARG)

# The positive control: HTRON vs Gaussian Reinforce on the Pathological Mountain Car
# (Bedi et al. 2106.08414), a delta x sigma grid at 20 seeds (QUICK=1: a smoke test under results/quick/control).
reproduce-control: $(STAMP)
	$(VPY) -m experiments.control $(if $(QUICK),--quick,) $(DIRTY_ARG)

# The mechanism: what a Cauchy head changes over a Gaussian one BEFORE any learning (the calibrated
# preset's initial networks, 8 inits x 125 episodes per scenario, head and sigma; ~5 min on 2 cores).
reproduce-mechanism: $(STAMP)
	$(VPY) -m experiments.mechanism $(if $(QUICK),--quick,) $(BACKEND_ARG) $(DIRTY_ARG)

# The learning ablation (protocol amendment 9): ablations, not the paper's method.
reproduce-ablation: $(STAMP)
	$(VPY) -m experiments.ablation $(if $(QUICK),--quick,) $(BACKEND_ARG) $(DIRTY_ARG)

# The mechanism in one target: exploration before learning, the learning ablation, and the trap
# (Table 1's end states; Table 1 trains Fig. 2's and Fig. 3's runs first where none are checkpointed).
reproduce-mechanism-all: reproduce-mechanism reproduce-ablation reproduce-table1

# The verdict at 20 seeds (protocol amendment 8): Fig. 2 calibrated, two other readings and
# the goal budget axis, HTRON minus the best Gaussian baseline and minus Reinforce with Welch intervals.
reproduce-verdict: $(STAMP)
	$(VPY) -m experiments.verdict $(if $(QUICK),--quick,) $(BACKEND_ARG) $(DIRTY_ARG)

# The sigma test (protocol amendment 13): HTRON, Reinforce and PPO on the goal scene at sigma
# 0.02-0.25, 20 seeds; does HTRON gain over Reinforce as sigma shrinks?
reproduce-sigma: $(STAMP)
	$(VPY) -m experiments.sigma_test $(if $(QUICK),--quick,) $(BACKEND_ARG) $(DIRTY_ARG)

# Every committed result re-made once, in dependency order, a piece at a time (experiments/campaign/plan.py;
# about 22 h on 2 cores): each finished piece's results are committed as it lands, and a rerun resumes at
# the first piece not done. CAMPAIGN_ARGS="--commit-to ../main --sync" runs in a clean clone and commits
# into ../main (docs/reproducing.md, "Re-making everything").
reproduce-all: $(STAMP)
	$(VPY) -m experiments.campaign run $(CAMPAIGN_ARGS) $(DIRTY_ARG)

# What the re-make has done, what is pending, and the time left.
reproduce-status: $(STAMP)
	$(VPY) -m experiments.campaign status $(DIRTY_ARG)

clean:
	rm -rf $(VENV) .pytest_cache

"""The paper's experimental setup, declared once: methods, scenarios, their labels and colours,
seeds and updates (full and --quick), the sigma of each figure, and where results go.

Methods and their facts (label, colour, in the paper or not, ...) come from
`htron_jax.registry` and scenarios from `envs.SCENARIOS`; this module only adds what the
figures need on top (the planners' names and colours, run sizes). The method tables below
(METHODS, COMPARED, LABELS, ...) are read from the registry at each access (`__getattr__`),
so a method registered later is in them.
"""

from __future__ import annotations

import os

import envs
from experiments.common.backend import DEFAULT_BACKEND, backend_folder, with_backend
from experiments.common.presets import DEFAULT_PRESET, PRESETS, algo_overrides, algo_presets, check_preset  # noqa: F401
from experiments.sweeps.runner import RunSpec, build
from htron_jax import registry

SCENARIOS = tuple(envs.SCENARIOS)
PLANNERS = ("dwa", "ego_graph")
PLANNER_LABELS = {"dwa": "DWA", "ego_graph": "Ego-graph"}
PLANNER_COLORS = {"dwa": "tab:gray", "ego_graph": "black"}
SCENARIO_TITLES = {"goal": "(a) Goal reaching", "obstacles": "(b) Obstacle avoidance", "terrain": "(c) Uneven terrain"}

# Paper, Fig. 2 caption: 300-step episodes, ~100-140 training episodes (30k-42k steps), 6 seeds.
FULL = dict(seeds=(0, 1, 2, 3, 4, 5), num_updates=120, chunk_updates=10, eval_episodes_per_seed=17)
QUICK = dict(seeds=(0, 1), num_updates=15, chunk_updates=5, eval_episodes_per_seed=10)
ROOT = "results"

# Presets: the env half per scenario (envs/presets.py) and the algorithm half per method
# (experiments/common/presets.py). `make reproduce-fig2` runs DEFAULT_PRESET ("calibrated");
# PRESET=literal (or --preset literal) runs the paper read literally.


# The curve figures: which scenarios each trains, and its budget as a multiple of the paper's.
# "budget" is not in the paper: Fig. 2's goal-reaching runs with 10x the episodes (the budget
# axis of protocol amendment 5), to see who learns the task when given the time.
FIGURES = {"fig2": (SCENARIOS, 1), "fig3": (SCENARIOS, 1), "budget": (("goal",), 10)}


def _method_tables() -> dict:
    """The registry's methods as the figures use them (see the module docstring)."""
    paper = registry.names(in_paper=True)  # the paper's six
    others = registry.names(in_paper=False)  # joined through a protocol amendment (SAC: amendment 13)
    compared = paper + others  # Fig. 2, Table 1 and the verdict
    return dict(
        METHODS=paper, NOT_IN_THE_PAPER=others, COMPARED=compared,
        LEARNS_ITS_SCALE=tuple(m.name for m in registry.methods() if m.learns_its_scale),
        GAUSSIAN=tuple(m.name for m in registry.methods(in_paper=True) if m.config.distribution == "gaussian"),  # Fig. 3's sigma 0.5
        LABELS={**{m.name: m.label for m in registry.methods()}, **PLANNER_LABELS},
        COLORS={**{m.name: m.color for m in registry.methods()}, **PLANNER_COLORS},
        QUICK_ALGO={m.name: dict(m.quick_overrides) for m in registry.methods() if m.quick_overrides},
        FIGURE_METHODS={"fig2": paper, "fig3": paper, "budget": paper},  # the paper's figures train the paper's six
        ALGO_PRESETS=algo_presets(),
    )


def __getattr__(name):
    tables = _method_tables()
    if name not in tables:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return tables[name]


# Fig. 2 and Table 1 with the methods that joined through protocol amendments (SAC): `--with-added`
# (make: WITH_ADDED=1) trains them beside the six and writes the same outputs under <target>_with_<names>/.
WITH_ADDED_TARGETS = ("fig2", "table1")


def figure_methods(figure: str, with_added: bool = False) -> tuple:
    """The methods a figure trains: the paper's six, plus the added ones with `with_added`."""
    methods = _method_tables()["FIGURE_METHODS"][figure]
    return methods + registry.names(in_paper=False) if with_added else methods


def target_name(target: str, with_added: bool = False) -> str:
    """The results folder's name: `target`, or e.g. fig2_with_sac when the added methods train too."""
    if not with_added:
        return target
    if target not in WITH_ADDED_TARGETS:
        raise ValueError(f"--with-added applies to {', '.join(WITH_ADDED_TARGETS)}, not {target!r}")
    return "_with_".join([target, "_".join(registry.names(in_paper=False))])


def settings(quick: bool):
    return QUICK if quick else FULL


def out_dir(target: str, quick: bool, preset: str = "literal", backend: str = DEFAULT_BACKEND):
    """results/<target> for the literal preset, results/<preset>/<target> otherwise; --quick
    under results/quick/; a backend other than C under results/[quick/]<backend>/."""
    parts = (["quick"] if quick else []) + ([] if preset == "literal" else [preset]) + [target]
    return backend_folder(os.path.join(ROOT, *parts), backend)


CHECKPOINTS_ENV = "HTRON_CHECKPOINTS"  # another folder for the targets' checkpoints (a shared disk; a fresh one)


def checkpoint_dir():
    """results/checkpoints/, or $HTRON_CHECKPOINTS: where every target's training programs
    checkpoint and find the runs another target finished."""
    return os.environ.get(CHECKPOINTS_ENV) or os.path.join(ROOT, "checkpoints")


def sigma_for(method: str, figure: str) -> float:
    """Fig. 2: sigma 0.25 for every method; Fig. 3: sigma 0.5 for the Gaussian baselines."""
    return 0.5 if (figure == "fig3" and method in _method_tables()["GAUSSIAN"]) else 0.25


def run_algo(method, quick, preset="literal") -> tuple:
    """A run's algo_overrides: the preset's fields for `method`, and on a --quick run its quick ones."""
    fields = {**algo_overrides(preset, method), **(registry.get(method).quick_overrides if quick else {})}
    return tuple(sorted(fields.items()))


def run_spec(method, scenario, sigma, quick, preset="literal", budget_factor=1, backend=DEFAULT_BACKEND):
    """One figure sweep: the paper's seeds and sizes, the preset's env and algorithm overrides
    written out in the spec (so its key and manifest name every value), on `backend`; a --quick
    run adds the method's quick overrides (run_algo)."""
    s = settings(quick)
    env = tuple(sorted(envs.preset_overrides(check_preset(preset), scenario).items()))
    algo = run_algo(method, quick, preset)
    return RunSpec(method=method, scenario=scenario, seeds=s["seeds"], sigmas=(sigma,),
                   num_updates=budget_factor * s["num_updates"], chunk_updates=budget_factor * s["chunk_updates"],
                   env_overrides=with_backend((("backend", "c"),) + env, backend), algo_overrides=algo)


def env_config(spec):
    """The env config a sweep trained on (built without compiling an env)."""
    return envs.NavConfig(scenario=spec.scenario, **dict(spec.env_overrides)).validate()


def scenario_env(specs):
    """The one env that the sweeps `specs` of a scenario trained on, built once to be shared by
    every method and planner evaluated there; sweeps on different envs are an error."""
    envs_of = {(s.scenario, s.env_overrides) for s in specs}
    if len(envs_of) != 1:
        raise ValueError(f"scenario_env: the sweeps must share one scenario and env, got {sorted(envs_of)}")
    scenario, overrides = envs_of.pop()
    return envs.make(f"htron_{scenario}", **dict(overrides))


def trainer_for(spec, env):
    """A sweep's trainer (its policy network and config) on an env built by `scenario_env`: runner.build's,
    given that env, so the methods of a scenario share one env instead of building one each."""
    return build(spec, env)[2]

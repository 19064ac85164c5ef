"""Amendment 9's runs: HTRON and Reinforce x four variants, two joint programs.

| program        | variants                              | updates x episodes per update |
| one per update | paper, normalised                     | 1200 x 1                      |
| 10 per update  | 10 per update, 10 per update + norm.  | 120 x 10                      |

A joint program trains specs that share their number of updates, so the variants with 10
episodes per update (120 updates) form their own program. Every spec is the calibrated
preset's goal spec (run_spec) with the variant's two fields added to its algo_overrides.
"""

from __future__ import annotations

import dataclasses

from experiments.paper.settings import run_spec

METHODS = ("htron", "reinforce")
SIGMA = 0.25
PRESET = "calibrated"
SCENARIO = "goal"
BUDGET_MULTIPLES = (1, 3, 10)  # reads, as multiples of the paper's episodes (amendment 8's budget cell)
# variant -> (episodes_per_update, return_normalisation); "paper" is Algorithm 1 / Williams as written
VARIANTS = {
    "paper": (1, "none"),
    "normalised": (1, "per_episode"),
    "10 per update": (10, "none"),
    "10 per update, normalised": (10, "per_episode"),
}
REFERENCE = "paper"
FULL = dict(seeds=tuple(range(6)), episodes=120, chunk_episodes=100, last=20)
QUICK = dict(seeds=(0, 1), episodes=10, chunk_episodes=10, last=2)  # reads at 10, 30 and 100 episodes


@dataclasses.dataclass(frozen=True)
class Run:
    """One spec of a program and the (method, variant) it stands for."""

    method: str
    variant: str
    spec: object


def total_episodes(size) -> int:
    return BUDGET_MULTIPLES[-1] * size["episodes"]


def reads(size) -> tuple:
    """((label, last episode), ...): where every run is read (each read averages the `last` episodes before it)."""
    return tuple((f"{k}x", k * size["episodes"]) for k in BUDGET_MULTIPLES)


def variant_spec(method: str, variant: str, size):
    """The calibrated goal spec of `method`, trained for the full budget with `variant`'s fields."""
    per_update, normalisation = VARIANTS[variant]
    total = total_episodes(size)
    if total % per_update or size["chunk_episodes"] % per_update:
        raise ValueError(f"variant {variant!r}: {per_update} episodes per update must divide {total} and "
                         f"the chunk of {size['chunk_episodes']} episodes")
    spec = run_spec(method, SCENARIO, SIGMA, False, PRESET)
    extra = {}
    if per_update != 1:
        extra["episodes_per_update"] = per_update
    if normalisation != "none":
        extra["return_normalisation"] = normalisation
    # the paper variant keeps exactly run_spec's overrides: its spec (and run key) is a plain budget run's
    algo = tuple(sorted({**dict(spec.algo_overrides), **extra}.items()))
    return dataclasses.replace(spec, seeds=size["seeds"], num_updates=total // per_update,
                               chunk_updates=size["chunk_episodes"] // per_update, algo_overrides=algo)


def make_programs(quick: bool) -> dict:
    """{program name: [Run, ...]}: the variants grouped by their number of updates."""
    size = QUICK if quick else FULL
    programs = {}
    for variant, (per_update, _) in VARIANTS.items():
        name = "one per update" if per_update == 1 else f"{per_update} per update"
        for method in METHODS:
            programs.setdefault(name, []).append(Run(method, variant, variant_spec(method, variant, size)))
    return programs

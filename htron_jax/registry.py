"""The methods, one entry each: the only place a method's facts live.

    method = registry.get("ppo")         # a Method: module, default config, label, colour, ...
    registry.names()                     # every method, in registration order
    registry.names(in_paper=False)       # the methods that are not the paper's (SAC)

Every consumer (make_config, the sweeps, the figures, the verdict, the docs) reads these
entries instead of naming a method, so adding a method is one `register` call here and its
algorithm module (docs/algorithms.md, "Adding a method"). The order of registration is the
order of every program, plot and table: do not reorder.
"""

from __future__ import annotations

import dataclasses
import json
import os
import types
from typing import Any, Callable, Mapping, Optional

from htron_jax import htron, ppo, reinforce, sac, trpo


@dataclasses.dataclass(frozen=True)
class Method:
    """One method. `module.make_algorithm(env, config, episode_length)` builds it; `config` is
    its default (its class is the method's config class)."""

    name: str
    module: types.ModuleType
    config: Any
    label: str  # on plots and in Table 1
    color: str  # a matplotlib colour
    # Gradient steps one update takes for `config` (experiments/common/budget.py); None: the
    # method counts its own in its metrics (`train/grad_steps`).
    gradient_steps_per_update: Callable[[Any, int], Optional[int]]
    short_label: str = ""  # in the docs' tables; default: `label`
    in_paper: bool = False  # False: joins the comparisons through a protocol amendment, in programs of its own
    learns_its_scale: bool = False  # a sweep's sigma is accepted and ignored
    quick_overrides: Mapping[str, Any] = dataclasses.field(default_factory=dict)  # a --quick run's config fields
    cost: float = 1.0  # relative training time of its runs, in units of one of the paper's methods
    tuned: Mapping[str, Mapping[str, Any]] = dataclasses.field(default_factory=dict)  # preset -> config fields

    def __post_init__(self):
        """Read-only mappings (an entry is shared by every consumer) and a filled short label."""
        set_ = object.__setattr__
        set_(self, "short_label", self.short_label or self.label)
        set_(self, "quick_overrides", types.MappingProxyType(dict(self.quick_overrides)))
        set_(self, "tuned", types.MappingProxyType({p: types.MappingProxyType(dict(f)) for p, f in self.tuned.items()}))


_REGISTRY: dict = {}
METHODS = types.MappingProxyType(_REGISTRY)  # name -> Method, read-only and always current


def register(method: Method) -> Method:
    """Add `method` after the others; ValueError if its entry is incomplete or clashes."""
    if not method.name.isidentifier() or method.name in _REGISTRY:
        raise ValueError(f"register: method name {method.name!r} is not an identifier or is taken; taken: {names()}")
    if not (method.label and method.color):
        raise ValueError(f"register: method {method.name!r} needs a label and a colour")
    if not callable(getattr(method.module, "make_algorithm", None)):
        raise ValueError(f"register: {method.module.__name__} has no make_algorithm(env, config, episode_length)")
    clash = [m.name for m in _REGISTRY.values() if type(m.config) is type(method.config) and m.module is not method.module]
    if clash:
        raise ValueError(f"register: {type(method.config).__name__} already belongs to {clash}'s module")
    if not method.cost > 0:
        raise ValueError(f"register: method {method.name!r} needs a positive cost, got {method.cost!r}")
    for what, fields in [("quick_overrides", method.quick_overrides), *method.tuned.items()]:
        unknown = sorted(set(fields) - {f.name for f in dataclasses.fields(method.config)})
        if unknown:
            raise ValueError(f"register: {method.name!r} {what} sets unknown config field(s) {unknown}")
        method.config.replace(**fields).validate()
    _REGISTRY[method.name] = method
    return method


def unregister(name: str) -> Method:
    """Remove a method (a test's toy, after the test)."""
    return _REGISTRY.pop(get(name).name)


def get(name: str) -> Method:
    if name not in _REGISTRY:
        raise ValueError(f"method must be one of {sorted(_REGISTRY)}, got {name!r}")
    return _REGISTRY[name]


def methods(in_paper: Optional[bool] = None) -> tuple:
    """The registered methods in order; `in_paper` True/False: only the paper's / only the others."""
    return tuple(m for m in _REGISTRY.values() if in_paper is None or m.in_paper == in_paper)


def names(in_paper: Optional[bool] = None) -> tuple:
    return tuple(m.name for m in methods(in_paper))


def module_for(config) -> types.ModuleType:
    """The algorithm module of a config (by its exact class); ValueError naming the known classes."""
    for m in _REGISTRY.values():
        if type(m.config) is type(config):
            return m.module
    known = list(dict.fromkeys(type(m.config).__name__ for m in _REGISTRY.values()))
    raise ValueError(f"config must be one of {known}, got {type(config).__name__}")


# ---- gradient steps per update: one optimizer update of the method's networks each -------
def one_step(config, episode_length):
    """Reinforce and HTRON: Eq. (7)'s estimate, one Adam step."""
    return 1


def ppo_steps(config, episode_length):
    """update_epochs x num_minibatches Adam steps, each on policy and value."""
    return config.update_epochs * config.num_minibatches


def trpo_steps(config, episode_length):
    """One trust-region policy step plus value_steps Adam steps on V."""
    return 1 + config.value_steps


def counts_its_own(config, episode_length):
    """SAC: grad_steps_per_env_step x the update's env steps once the buffer holds min_replay,
    so a seed whose episodes end early fills it later; each run reads its own counter."""
    return None


TUNED_PATH = os.path.join(os.path.dirname(__file__), "tuned.json")


def read_tuned(path=TUNED_PATH) -> dict:
    """{preset: {method: config fields}}: the presets' algorithm half as data, so that taking the
    study's choices changes no training code (htron_jax/tuned.json says where they come from)."""
    with open(path, encoding="utf-8") as f:
        table = json.load(f)
    return {preset: methods for preset, methods in table.items() if preset != "about"}


_TUNED = read_tuned()


def tuned_fields(name):
    """A method's `tuned` entry: `literal` the paper's defaults; every other preset its fields in
    tuned.json (the calibrated learning rates: the study's tuning, results/study/tuning.md)."""
    return {"literal": {}, **{preset: dict(methods[name]) for preset, methods in _TUNED.items() if name in methods}}


# ---- the methods, in the order of every program, plot and table ---------------------------
# The paper's six; their tuned fields: tuned.json (the calibrated ones: results/study/tuning.md).
register(Method("htron", htron, htron.HTRONConfig(), "HTRON (ours)", "tab:red", one_step, short_label="HTRON",
                in_paper=True, tuned=tuned_fields("htron")))
register(Method("reinforce", reinforce, reinforce.ReinforceConfig(), "Reinforce", "tab:blue", one_step,
                in_paper=True, tuned=tuned_fields("reinforce")))
register(Method("ppo", ppo, ppo.PPOConfig(), "PPO", "tab:green", ppo_steps, in_paper=True,
                tuned=tuned_fields("ppo")))
register(Method("trpo", trpo, trpo.TRPOConfig(), "TRPO", "tab:purple", trpo_steps, in_paper=True,
                tuned=tuned_fields("trpo")))
register(Method("ppo_cauchy", ppo, ppo.PPOConfig(distribution="cauchy"), "PPO (Cauchy)", "tab:olive", ppo_steps,
                in_paper=True, tuned=tuned_fields("ppo_cauchy")))
register(Method("trpo_cauchy", trpo, trpo.TRPOConfig(distribution="cauchy"), "TRPO (Cauchy)", "tab:brown", trpo_steps,
                in_paper=True, tuned=tuned_fields("trpo_cauchy")))
# Off-policy; not one of the paper's methods: it joins the figures, Table 1, the study and the
# verdict through protocol amendment 13 (results/study/protocol.md). Its learning rate: the same
# tuning rule on the same seeds (results/study/tuning_added.md). A smoke test's runs are a few
# episodes long, so it starts learning after one episode, not 2,000 steps. Cost: its gradient
# steps (75 per episode, batch 256, 2 x 256 networks) make its runs the longest (measured on 2 cores).
register(Method("sac", sac, sac.SACConfig(), "SAC", "tab:cyan", counts_its_own, learns_its_scale=True,
                quick_overrides={"min_replay": 256}, cost=15.0, tuned=tuned_fields("sac")))

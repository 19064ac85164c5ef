"""One compatibility fix so Brax's own trainers run on these envs with the pinned packages.

brax 0.14.2 (the newest release) calls `jax.device_put_replicated` in its PPO, SAC, APG and
`brax.training.pmap`; jax 0.10 removed that name from its public namespace, so
`brax.training.agents.ppo.train(...)` fails with an AttributeError before its first step.
The implementation still ships inside jax (`jax._src.api`). `install()` puts it back, only
when the name is missing, and changes nothing else; `import envs` calls it, so a script that
does `import envs` and then Brax's trainers needs no patch of its own. Remove this module
once brax no longer calls the old name (or jax is pinned below 0.10).
"""

from __future__ import annotations

import jax


def _stacked_put(x, devices):
    """Fallback if jax ever drops the private implementation too: stack one copy per device
    along a new leading axis, each slice on its device (what the old function returned)."""
    import numpy as np

    def put(leaf):
        leaf = np.asarray(leaf)
        shards = [jax.device_put(leaf[None], d) for d in devices]
        mesh = jax.sharding.Mesh(np.array(devices), ("d",))
        sharding = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("d"))
        return jax.make_array_from_single_device_arrays((len(devices),) + leaf.shape, sharding, shards)

    if not devices:
        raise ValueError("device_put_replicated: `devices` must be a non-empty sequence")
    return jax.tree.map(put, x)


def install() -> bool:
    """Restore `jax.device_put_replicated` if this jax lacks it. True if it was restored."""
    if hasattr(jax, "device_put_replicated"):
        return False
    try:
        from jax._src.api import device_put_replicated as implementation
    except ImportError:
        implementation = _stacked_put
    jax.device_put_replicated = implementation
    return True


RESTORED = install()

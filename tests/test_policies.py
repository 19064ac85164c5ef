"""Fig. 2's committed policies (experiments/paper/policies.py): saved and loaded bit for bit, loaded
only under today's run key, and, once committed, they give Table 1's numbers."""

from __future__ import annotations

import json
import os

import jax
import numpy as np
import pytest

from experiments.paper import policies
from experiments.sweeps.runner import RunSpec, run_sweep

SPEC = RunSpec(method="htron", scenario="goal", seeds=(0, 1), sigmas=(0.25,), num_updates=2, chunk_updates=2,
               env_overrides=(("backend", "c"), ("episode_length", 20)))


@pytest.fixture(scope="module")
def trained():
    return run_sweep(SPEC)


def _commit(folder, result, key=None):
    policies.save(str(folder), {("htron", "goal"): result})
    (folder / "manifest.json").write_text(json.dumps({"config": {"run_keys": {"htron/goal": key or SPEC.key()}}}))


def test_a_saved_policy_loads_bit_for_bit_and_acts_as_the_trained_one(tmp_path, trained):
    _commit(tmp_path, trained)
    run = policies.load_runs(str(tmp_path), [SPEC])[("htron", "goal")]
    for a, b in zip(jax.tree.leaves(trained.policy), jax.tree.leaves(run.policy)):
        assert a.dtype == b.dtype and np.array_equal(np.asarray(a), b)
    assert jax.tree.structure(run.policy) == jax.tree.structure(trained.policy)
    assert run.wall_time_s == trained.wall_time_s and run.spec == SPEC
    # the stored file holds policy parameters only, compressed, and the same runs give the same bytes
    with np.load(tmp_path / policies.FILE) as data:
        assert all(k.startswith("htron/goal/") for k in data.files)
    first = (tmp_path / policies.FILE).read_bytes()
    _commit(tmp_path, trained)
    assert (tmp_path / policies.FILE).read_bytes() == first
    import zipfile

    assert {i.date_time for i in zipfile.ZipFile(tmp_path / policies.FILE).infolist()} == {(1980, 1, 1, 0, 0, 0)}
    from experiments.paper.table1 import LearnedEvaluator
    from experiments.sweeps.runner import build_env

    evaluate = LearnedEvaluator(build_env(SPEC), 3)
    for sample in (False, True):
        a, b = evaluate(trained, sample), evaluate(run, sample)
        assert {k: v.tobytes() for k, v in a.items()} == {k: v.tobytes() for k, v in b.items()}


def test_a_policy_of_another_key_is_not_loaded_and_a_changed_network_is_an_error(tmp_path, trained):
    _commit(tmp_path, trained, key="htron-goal-000000000000")
    assert policies.load_runs(str(tmp_path), [SPEC]) is None
    assert policies.load_runs(str(tmp_path / "nowhere"), [SPEC]) is None
    _commit(tmp_path, trained)
    with np.load(tmp_path / policies.FILE) as data:
        arrays = dict(data)
    arrays["htron/goal/000"] = arrays["htron/goal/000"][..., :1]
    np.savez_compressed(tmp_path / policies.FILE, **arrays)
    with pytest.raises(ValueError, match="leaf of shape"):
        policies.load_runs(str(tmp_path), [SPEC])


EVALUATE = """
import json, sys
from experiments.paper import policies
from experiments.paper.settings import scenario_env
from experiments.paper.table1 import LearnedEvaluator
act, spec = policies.load_policy(sys.argv[1], "htron", "goal", seed=0, deterministic=False)
run = policies.load_runs(sys.argv[1], [spec])[("htron", "goal")]
sampled = LearnedEvaluator(scenario_env([spec]), 17)(run, sample=True)
print(json.dumps([int((sampled["success"][i] > 0.5).sum()) for i in range(len(spec.seeds))]))
"""


@pytest.mark.slow  # a full-optimisation compile in a subprocess: ~15 s
def test_the_committed_fig2_policies_give_table_1s_numbers():
    """HTRON's goal-scene rows of the committed calibrated Table 1, re-evaluated from the committed
    Fig. 2 policies (no training), compiled as they were made (the manifest's XLA flags: a run key
    names them). Until the re-make commits them, Fig. 2 must be pending."""
    import subprocess
    import sys

    from experiments.common.rows import load_rows
    from experiments.common import results_index as ri

    folder = os.path.join("results", "calibrated", "fig2")
    if not os.path.exists(os.path.join(folder, policies.FILE)):
        assert os.path.join(folder, "manifest.json") in ri.pending()
        return
    with open(os.path.join(folder, "manifest.json")) as f:
        flags = json.load(f)["xla_flags"]
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run([sys.executable, "-c", EVALUATE, folder], cwd=repo, capture_output=True, text=True,
                         env={**os.environ, "XLA_FLAGS": flags, "PYTHONPATH": repo}, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    rows = [r for r in load_rows(os.path.join("results", "calibrated", "table1", "per_seed.csv"), {"success": int})
            if r["scenario"] == "goal" and r["method"] == "htron"]
    assert json.loads(out.stdout.strip().splitlines()[-1]) == [r["success"] for r in rows]

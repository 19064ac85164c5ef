"""The engine switch (`--backend`, make `BACKEND=`): the default C engine keeps every spec, key
and folder of the committed results; MJX gets its own specs, keys and folders under
results/mjx/, which the reproduction check calls new; `make bench-gpu` writes nothing without
an accelerator. Nothing here compiles an env, except the slow QUICK Fig. 2 on MJX."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from experiments.bench import gpu
from experiments.common.backend import backend_argv, backend_folder, on_backend, with_backend
from experiments.common.cli import experiment_parser, output_folder
from experiments.common.provenance import atomic_write_json
from experiments.common.reproduced import IDENTICAL, report
from experiments.paper import settings
from experiments.paper.settings import FIGURES, METHODS, out_dir, run_spec, sigma_for
from experiments.sweeps import cli as sweep

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def all_specs(**backend):
    return [run_spec(m, sc, sigma_for(m, fig), quick, preset, FIGURES[fig][1], **backend)
            for fig in FIGURES for sc in FIGURES[fig][0] for m in METHODS
            for quick in (False, True) for preset in ("literal", "calibrated")]


def test_default_backend_leaves_every_spec_and_key_as_it_was():
    default, explicit, mjx = all_specs(), all_specs(backend="c"), all_specs(backend="mjx")
    assert default == explicit and [s.key() for s in default] == [s.key() for s in explicit]
    for c, m in zip(default, mjx):
        assert c.env_overrides[0] == ("backend", "c") and m.env_overrides[0] == ("backend", "mjx")
        assert m.env_overrides[1:] == c.env_overrides[1:] and m.key() != c.key()


@pytest.mark.parametrize("folder", ["results/calibrated/fig2", "results/fig2", "results/calibrated/budget"])
def test_committed_manifests_name_the_default_specs_env(folder):
    """The committed figures' env_overrides, in order (the key hashes them), are the default spec's."""
    with open(os.path.join(REPO, folder, "manifest.json")) as f:
        config = json.load(f)["config"]
    preset, figure = config.get("preset", "literal"), config["figure"]
    first = run_spec("htron", FIGURES[figure][0][0], sigma_for("htron", figure), False, preset, FIGURES[figure][1])
    assert list(config["env_overrides"].items()) == list(first.env_overrides)


def test_with_backend_replaces_in_place_and_checks():
    over = (("backend", "c"), ("episode_length", 50))
    assert with_backend(over, "c") == over
    assert with_backend(over, "mjx") == (("backend", "mjx"), ("episode_length", 50))
    with pytest.raises(ValueError, match="'gpu'"):
        with_backend(over, "gpu")
    with pytest.raises(ValueError, match="name no backend"):
        with_backend((("episode_length", 50),), "mjx")
    spec = run_spec("htron", "goal", 0.25, True, "calibrated")
    assert on_backend(spec, "c") == spec and dict(on_backend(spec, "mjx").env_overrides)["backend"] == "mjx"
    assert backend_argv("c") == [] and backend_argv("mjx") == ["--backend", "mjx"]


def test_other_backends_write_beside_the_committed_results():
    assert out_dir("fig2", False, "calibrated") == os.path.join("results", "calibrated", "fig2")
    assert out_dir("fig2", False, "calibrated", "mjx") == os.path.join("results", "mjx", "calibrated", "fig2")
    assert out_dir("fig2", True, "literal", "mjx") == os.path.join("results", "quick", "mjx", "fig2")
    assert backend_folder("/tmp/x", "mjx") == os.path.join("/tmp/x", "mjx")
    with pytest.raises(ValueError, match="'cuda'"):
        backend_folder("results/fig2", "cuda")
    parser = experiment_parser("p", "d", "verdict", "q")
    assert output_folder(parser.parse_args([]), "verdict") == os.path.join("results", "verdict")
    assert output_folder(parser.parse_args(["--quick", "--backend", "mjx"]), "verdict") == \
        os.path.join("results", "quick", "mjx", "verdict")
    assert output_folder(parser.parse_args(["--backend", "mjx", "--out", "o"]), "verdict") == "o"


def test_reproduction_check_calls_mjx_results_new(tmp_path):
    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    c_dir, mjx_dir = tmp_path / out_dir("fig2", False, "calibrated"), tmp_path / out_dir("fig2", False, "calibrated", "mjx")
    for folder in (c_dir, mjx_dir):
        folder.mkdir(parents=True)
        (folder / "summary.csv").write_text("a\n1\n")
        atomic_write_json(str(folder / "manifest.json"), {"outputs": ["summary.csv"]})
    git("init", "-q")
    git("add", os.path.relpath(c_dir, tmp_path))
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "c results")
    lines = report(str(mjx_dir), repo=str(tmp_path), echo=lambda _: None)
    assert all(v.startswith("new") for v in lines.values()), lines
    assert report(str(c_dir), repo=str(tmp_path), echo=lambda _: None)[
        os.path.join(out_dir("fig2", False, "calibrated"), "summary.csv")] == IDENTICAL


def test_sweep_cli_backend():
    base = ["--methods", "htron", "--scenarios", "goal", "--seeds", "0", "--updates", "2", "--chunk", "1"]
    (c,), (m,) = sweep.prepare(base).cells, sweep.prepare(base + ["--backend", "mjx"]).cells
    assert c.spec.env_overrides[0] == ("backend", "c") and m.spec.env_overrides[0] == ("backend", "mjx")
    assert c.spec == sweep.prepare(base + ["--backend", "c"]).cells[0].spec  # explicit c: the same cell
    assert sweep.prepare(base + ["--backend", "mjx"]).out.startswith(os.path.join("results", "mjx", "sweeps"))
    with pytest.raises(SystemExit):  # the engine given twice
        sweep.prepare(base + ["--backend", "mjx", "--env", "backend=c"])


TARGETS = ["reproduce-fig2", "reproduce-fig3", "reproduce-table1", "reproduce-fig4", "reproduce-budget",
           "reproduce-mechanism", "reproduce-ablation", "reproduce-verdict", "study", "sweep"]


@pytest.mark.parametrize("target", TARGETS)
def test_make_passes_backend_only_when_given(target):
    def dry(*extra):
        return subprocess.run(["make", "-n", "-o", ".venv/.installed", target, *extra], cwd=REPO,
                              capture_output=True, text=True, check=True).stdout

    assert "--backend mjx" in dry("BACKEND=mjx") and "--backend" not in dry()


def test_bench_gpu_without_an_accelerator_writes_nothing(tmp_path, capsys):
    import jax

    if jax.default_backend() != "cpu":
        pytest.skip("this machine has an accelerator")
    out = tmp_path / "gpu.json"
    assert gpu.main(["--out", str(out)]) == 0
    assert not out.exists() and "no accelerator" in capsys.readouterr().out


@pytest.mark.slow  # QUICK Fig. 2 (the paper's six) on MJX from scratch: about 5 min in make test-all on 2 cores
def test_quick_fig2_runs_on_mjx(tmp_path, monkeypatch):
    """The whole target in a scratch folder: every scenario (per-episode layouts, the obstacle
    lidar, terrain) trains on MJX, and its manifest records the engine and the MJX keys."""
    env = {**os.environ, "PYTHONPATH": REPO}
    subprocess.run([sys.executable, "-m", "experiments.paper", "fig2", "--quick", "--backend", "mjx"], cwd=tmp_path,
                   env=env, check=True, timeout=5400)
    folder = tmp_path / out_dir("fig2", True, "calibrated", "mjx")
    with open(folder / "manifest.json") as f:
        run = json.load(f)
    config = run["config"]
    assert config["backend"] == "mjx" and config["env_overrides"]["backend"] == "mjx"
    monkeypatch.setenv("XLA_FLAGS", run["xla_flags"])  # a key names the flags: --quick's, not this process's
    want = {f"{m}/{sc}": run_spec(m, sc, 0.25, True, "calibrated", backend="mjx").key()
            for m in settings.figure_methods("fig2") for sc in FIGURES["fig2"][0]}
    assert config["run_keys"] == want
    rows = (folder / "curves.csv").read_text().splitlines()
    assert len(rows) == 1 + len(want) * 2 * 15  # 2 seeds x 15 episodes per run

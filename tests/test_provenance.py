"""Manifests carry no machine paths, the command reads as retyped from the repo root, and
"dirty" means one thing: uncommitted code under envs/, htron_jax/, experiments/."""

from __future__ import annotations

import os

import pytest

from git_repos import committed_repo, git

from experiments.common import cli, provenance
from experiments.common.provenance import cpu_model_and_isa

REPO = provenance.REPO_ROOT


def strings(obj):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield str(k)
            yield from strings(v)
    elif isinstance(obj, (list, tuple)):
        for v in obj:
            yield from strings(v)
    elif isinstance(obj, str):
        yield obj


def test_manifest_has_no_absolute_paths(monkeypatch):
    monkeypatch.setattr("sys.argv", [os.path.join(REPO, "experiments", "paper", "cli.py"), "fig2", "--out",
                                     os.path.join(REPO, "results", "x")])
    m = provenance.manifest(config={"out": os.path.join(REPO, "results", "fig2"), "tmp": "/tmp/scratch/b.json",
                                    "nested": [{"file": REPO + "/envs/config.py"}], "root": REPO},
                            seeds=[0], wall_time_s=0.0, outputs=[os.path.join(REPO, "results", "fig2", "a.csv")])
    bad = [s for s in strings(m) if s.startswith("/") or REPO in s or os.path.realpath(REPO) in s]
    assert bad == []
    assert m["config"] == {"out": "results/fig2", "tmp": "<outside repo>/b.json",
                           "nested": [{"file": "envs/config.py"}], "root": "."}
    assert m["outputs"] == ["results/fig2/a.csv"]
    assert "cwd" not in m or not os.path.isabs(m["cwd"])


def test_command_line_is_repo_relative():
    script = os.path.join(REPO, "experiments", "paper", "cli.py")
    assert provenance.command_line([script, "fig2", "--quick"], main_module="experiments.paper") == \
        "python -m experiments.paper fig2 --quick"
    # `python -m experiments.paper` runs experiments/paper/__main__.py: recorded without __main__
    assert provenance.command_line([script, "fig2"], main_module="experiments.paper.__main__") == \
        "python -m experiments.paper fig2"
    assert provenance.command_line([script, "fig2"]) == "python experiments/paper/cli.py fig2"
    assert provenance.command_line(["/usr/bin/tool", "--out", "/tmp/o.json"]) == "python tool --out <outside repo>/o.json"


def test_dirty_means_uncommitted_code_under_the_code_folders(tmp_path, monkeypatch):
    committed_repo(tmp_path, ("envs/a.py", "README.md"))
    monkeypatch.setattr(provenance, "REPO_ROOT", str(tmp_path))
    commit = provenance.git_state()[0]
    assert len(commit) == 40 and provenance.git_state() == (commit, False)
    (tmp_path / "README.md").write_text("edited\n")  # not code: still clean
    (tmp_path / "htron_jax").mkdir()
    (tmp_path / "htron_jax" / "notes.txt").write_text("untracked, not .py\n")
    assert provenance.git_state() == (commit, False)
    (tmp_path / "htron_jax" / "new.py").write_text("y = 2\n")  # untracked code: dirty
    assert provenance.git_state() == (commit, True)
    (tmp_path / "htron_jax" / "new.py").unlink()
    (tmp_path / "envs" / "a.py").write_text("x = 2\n")  # tracked code changed: dirty
    assert provenance.git_commit() == commit + "-dirty"


def test_a_smoke_test_compiles_as_make_test_and_its_manifest_says_so(monkeypatch):
    """--quick appends QUICK_XLA_FLAGS to the user's XLA_FLAGS, only before JAX's backend starts
    (after, the flags would silently not apply); a manifest records the flags in force."""
    from jax._src import xla_bridge

    monkeypatch.setenv("XLA_FLAGS", "--xla_mine=1")
    monkeypatch.setattr(xla_bridge, "backends_are_initialized", lambda: False)
    assert cli.compile_for_a_smoke_test() == "--xla_mine=1 " + cli.QUICK_XLA_FLAGS == os.environ["XLA_FLAGS"]
    assert provenance.manifest(config={}, seeds=[0], wall_time_s=0.0)["xla_flags"] == os.environ["XLA_FLAGS"]
    monkeypatch.setattr(xla_bridge, "backends_are_initialized", lambda: True)
    with pytest.raises(RuntimeError, match="already started"):
        cli.compile_for_a_smoke_test()
    monkeypatch.delenv("XLA_FLAGS")
    assert "xla_flags" not in provenance.manifest(config={}, seeds=[0], wall_time_s=0.0)
    # ... and they are the flags `make test` compiles with (the Makefile cannot import them)
    with open(os.path.join(REPO, "Makefile")) as f:
        line = next(x for x in f if x.startswith("TEST_XLA_FLAGS"))
    assert line.split("$(XLA_FLAGS)")[1].strip().rstrip(")").strip() == cli.QUICK_XLA_FLAGS


def test_the_manifest_names_the_cpu_and_its_vector_extensions(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nmodel name\t: Some CPU 9000\nflags\t\t: fpu sse4_2 avx avx2 fma avx512f\n\n"
                    "processor\t: 1\nmodel name\t: Some CPU 9000\nflags\t\t: fpu sse4_2 avx avx2 fma avx512f\n")
    assert cpu_model_and_isa(str(info)) == {"cpu_model": "Some CPU 9000", "cpu_simd": ["sse4_2", "avx", "avx2", "fma", "avx512f"]}
    assert cpu_model_and_isa(str(tmp_path / "missing")) == {}

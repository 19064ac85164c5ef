"""No result from a dirty tree: a command that writes under results/ refuses to start while code
is uncommitted (naming the files), --allow-dirty overrides it and the manifest says so, and
output elsewhere (a test's tmp folder, results/quick/) is never refused, so the suite runs on a
developer's dirty tree. On a temporary git repository standing in for REPO_ROOT."""

from __future__ import annotations

import ast
import json
import os
import re
import subprocess
import sys

import pytest

from experiments.bench import reproduce
from git_repos import committed_repo, git

from experiments.common import provenance

REPO = provenance.REPO_ROOT


@pytest.fixture
def repo(tmp_path, monkeypatch):
    """A committed repo (code, pyproject.toml, one result) as REPO_ROOT and the cwd."""
    committed_repo(tmp_path, ("envs/a.py", "pyproject.toml", "results/fig2/summary.csv", "README.md"))
    monkeypatch.setattr(provenance, "REPO_ROOT", str(tmp_path))
    monkeypatch.setattr(provenance, "_START", None)  # this repo's start, recorded by its first refuse_dirty_tree
    monkeypatch.chdir(tmp_path)
    return tmp_path


def refused(capsys, *outputs, allow_dirty=False):
    """The refusal's message, None when the call went on."""
    try:
        provenance.refuse_dirty_tree(allow_dirty, *outputs)
    except SystemExit as e:
        assert e.code == 2
        return capsys.readouterr().err
    return None


def test_uncommitted_code_is_refused_and_named(repo, capsys):
    assert refused(capsys, "results/fig2") is None and provenance.dirty_files() == []
    (repo / "envs" / "a.py").write_text("x = 2\n")
    (repo / "pyproject.toml").write_text("changed\n")
    (repo / "htron_jax").mkdir()
    (repo / "htron_jax" / "new.py").write_text("y = 1\n")  # untracked code counts, as in git_state
    (repo / "htron_jax" / "notes.txt").write_text("not code\n")
    message = refused(capsys, "results/fig2")
    assert message is not None
    named = re.findall(r"^  (\S+)$", message, re.M)
    assert named == ["envs/a.py", "htron_jax/new.py", "pyproject.toml"]
    assert "--allow-dirty" in message and "results/fig2" in message and "Traceback" not in message
    assert provenance.git_state()[1] is True and provenance.dirty_files() == named  # one notion of dirty


def test_changed_results_are_not_dirty(repo, capsys):
    (repo / "results" / "fig2" / "summary.csv").write_text("x = 2\n")
    (repo / "results" / "fig2" / "new.py").write_text("not code: under results/\n")
    (repo / "README.md").write_text("edited\n")
    assert refused(capsys, "results/fig2") is None and provenance.git_state()[1] is False


def test_output_outside_results_or_in_quick_is_never_refused(repo, tmp_path_factory, capsys):
    (repo / "envs" / "a.py").write_text("x = 2\n")
    elsewhere = tmp_path_factory.mktemp("out")
    for out in (str(elsewhere), str(elsewhere / "results" / "fig2"), "results/quick/fig2", "results/_scratch/x",
                "docs/table.md"):
        assert refused(capsys, out) is None, out
    assert refused(capsys, str(elsewhere), os.path.join(repo, "results", "bench", "x.json")) is not None
    assert refused(capsys, "results") is not None


def test_the_folders_written_from_any_tree_are_never_committed():
    for folder in provenance.SCRATCH_RESULTS:
        assert subprocess.run(["git", "check-ignore", "-q", f"{folder}/x.csv"], cwd=REPO).returncode == 0, folder


def test_allow_dirty_runs_and_the_manifest_records_it(repo, capsys):
    """End to end through an entry point (the cheap one: bench.reproduce, no training)."""
    (repo / "envs" / "a.py").write_text("x = 2\n")
    out = os.path.join("results", "bench", "reproduce.json")
    with pytest.raises(SystemExit) as e:
        reproduce.main(["--out", out])
    assert e.value.code == 2 and "envs/a.py" in capsys.readouterr().err and not os.path.exists(out)
    reproduce.main(["--out", out, "--allow-dirty"])
    with open(out) as f:
        assert json.load(f)["allow_dirty"] is True
    reproduce.main(["--out", str(repo / "elsewhere.json")])  # no flag: nothing to record
    with open(repo / "elsewhere.json") as f:
        assert "allow_dirty" not in json.load(f)


def test_the_refusal_is_exit_status_2_without_a_traceback(repo):
    (repo / "envs" / "a.py").write_text("x = 2\n")
    code = ("import sys; from experiments.common import provenance as p; p.REPO_ROOT = sys.argv[1]; "
            "p.refuse_dirty_tree(False, sys.argv[1] + '/results/fig2')")
    out = subprocess.run([sys.executable, "-c", code, str(repo)], cwd=REPO, capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": REPO}, timeout=120)
    assert out.returncode == 2 and "envs/a.py" in out.stderr and "Traceback" not in out.stderr


def test_every_entry_point_is_wired():
    """Each module under experiments/ (docs/ aside: it writes docs, not results) that builds a parser
    adds --allow-dirty, and each one with a main() calls refuse_dirty_tree."""
    bad = []
    for folder, _, files in os.walk(os.path.join(REPO, "experiments")):
        for name in files:
            path = os.path.join(folder, name)
            rel = os.path.relpath(path, REPO)
            if not name.endswith(".py") or rel.startswith(os.path.join("experiments", "docs")):
                continue
            source = open(path).read()
            calls = {n.func.attr if isinstance(n.func, ast.Attribute) else getattr(n.func, "id", None)
                     for n in ast.walk(ast.parse(source)) if isinstance(n, ast.Call)}
            if "ArgumentParser" in calls and "add_allow_dirty_argument" not in calls:
                bad.append(f"{rel}: a parser without add_allow_dirty_argument")
            if re.search(r"^def main\(", source, re.M) and "refuse_dirty_tree" not in calls:
                bad.append(f"{rel}: main() without refuse_dirty_tree")
    assert not bad, bad


def test_make_passes_allow_dirty_to_every_results_target():
    with open(os.path.join(REPO, "Makefile")) as f:
        recipes = [line for line in f if re.match(r"\t(timeout \d+ )?\$\(VPY\) -m experiments\.", line)]
    assert len(recipes) > 20
    assert [r for r in recipes if "$(DIRTY_ARG)" not in r and "experiments.docs" not in r] == []

    def dry(*extra):
        return subprocess.run(["make", "-n", "-o", ".venv/.installed", "reproduce-fig2", *extra], cwd=REPO,
                              capture_output=True, text=True, check=True).stdout

    assert "--allow-dirty" in dry("ALLOW_DIRTY=1") and "--allow-dirty" not in dry()

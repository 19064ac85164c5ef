"""experiments.common.revisions: a file, a tree and a checkout of another revision, on a throwaway repository."""

from __future__ import annotations

import shutil
import subprocess

from experiments.common import revisions
from git_repos import committed_repo, git


def _two_commits(tmp_path):
    repo = committed_repo(tmp_path / "repo", ["envs/a.py", "docs/b.md"])
    first = revisions.head(str(repo))
    (repo / "envs/a.py").write_text("x = 2\n")
    git(repo, "commit", "-qam", "second")
    return repo, first


def test_a_file_at_a_revision_and_none_where_it_has_none(tmp_path):
    repo, first = _two_commits(tmp_path)
    assert revisions.file_at(first, "envs/a.py", str(repo)) == b"x = 1\n"
    assert revisions.file_at("HEAD", "envs/a.py", str(repo)) == b"x = 2\n"
    assert revisions.file_at("HEAD", "envs/missing.py", str(repo)) is None
    assert revisions.file_at("no-such-rev", "envs/a.py", str(repo)) is None


def test_a_tree_at_a_revision_holds_only_the_paths_asked_for(tmp_path):
    repo, first = _two_commits(tmp_path)
    dest = tmp_path / "tree"
    assert revisions.tree_at(first, str(dest), ("envs",), str(repo))
    assert (dest / "envs/a.py").read_text() == "x = 1\n" and not (dest / "docs").exists()
    assert not revisions.tree_at(first, str(tmp_path / "none"), ("nowhere",), str(repo))


def test_a_worktree_is_a_fresh_checkout_of_the_revision(tmp_path):
    repo, first = _two_commits(tmp_path)
    (repo / "untracked.txt").write_text("mine\n")
    path = revisions.worktree(first, str(tmp_path / "wt"), str(repo))
    assert revisions.head(path) == first and (tmp_path / "wt/envs/a.py").read_text() == "x = 1\n"
    assert not (tmp_path / "wt/untracked.txt").exists()
    shutil.rmtree(path)
    revisions.prune_worktrees(str(repo))
    listed = subprocess.run(["git", "worktree", "list"], cwd=repo, capture_output=True, text=True).stdout
    assert str(tmp_path / "wt") not in listed


def test_the_lidar_bench_loads_envs_lidar_as_at_a_revision():
    from envs import lidar
    from experiments.bench.lidar import load_lidar_at

    module = load_lidar_at("HEAD")
    assert module is not lidar and sorted(n for n in vars(module) if not n.startswith("_")) == \
        sorted(n for n in vars(lidar) if not n.startswith("_"))

"""Another revision of this repository, read through git: one file of it, some folders of its
tree, or a whole checkout. Every command that compares with a revision (the reproduction
report, the results index's digests, the benches that time older code) reads it here.
Only the standard library and git, so the results index's test needs no JAX."""

from __future__ import annotations

import os
import subprocess
import tarfile
import tempfile
from typing import Optional

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def file_at(rev: str, rel: str, repo: str = ROOT) -> Optional[bytes]:
    """The file `rel` (repo-relative) as it is at `rev`, or None where `rev` has no such file
    (or there is no git)."""
    try:
        out = subprocess.run(["git", "show", f"{rev}:{rel}"], cwd=repo, capture_output=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout if out.returncode == 0 else None


def tree_at(rev: str, dest: str, paths=(), repo: str = ROOT) -> bool:
    """`paths` (folders or files; all when empty) of `rev`'s tree extracted under `dest`:
    False where git cannot make the archive (an unknown revision or path)."""
    with tempfile.TemporaryDirectory() as tmp:
        archive = os.path.join(tmp, "tree.tar")
        made = subprocess.run(["git", "archive", "--format=tar", "-o", archive, rev, *paths], cwd=repo,
                              capture_output=True, timeout=60)
        if made.returncode != 0:
            return False
        with tarfile.open(archive) as tar:
            tar.extractall(dest, filter="data")
    return True


def worktree(rev: str, path: str, repo: str = ROOT) -> str:
    """A fresh detached checkout of `rev` at `path` (no venv, checkpoints or untracked results);
    remove it with shutil.rmtree, then prune_worktrees()."""
    subprocess.run(["git", "worktree", "add", "--detach", "--force", path, rev], cwd=repo, check=True,
                   capture_output=True)
    return path


def prune_worktrees(repo: str = ROOT) -> None:
    """Forget the worktrees whose folders are gone."""
    subprocess.run(["git", "worktree", "prune"], cwd=repo, capture_output=True)


def head(repo: str = ROOT) -> str:
    """The commit `repo` has checked out."""
    return subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True,
                          check=True).stdout.strip()

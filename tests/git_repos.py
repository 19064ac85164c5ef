"""A throwaway committed git repository for the provenance tests (git state, dirty trees)."""

from __future__ import annotations

import subprocess


def git(repo, *args):
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=repo, check=True,
                   capture_output=True)


def committed_repo(path, files):
    """`path` as a git repository whose one commit holds `files` (repo-relative), each `x = 1`."""
    for rel in files:
        (path / rel).parent.mkdir(parents=True, exist_ok=True)
        (path / rel).write_text("x = 1\n")
    git(path, "init", "-q")
    git(path, "add", ".")
    git(path, "commit", "-qm", "init")
    return path

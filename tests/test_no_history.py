"""No history in the tracked files: no "issue N", no commit hash naming a model or a run, no wording
about how the work was done. History belongs in CHANGELOG.md, the one file exempt; data files
(manifests, CSV, JSON) keep their commits, which are provenance."""

from __future__ import annotations

import re
import subprocess

from experiments.common.provenance import REPO_ROOT

# this file plants the words it looks for; the results index is the manifests' provenance, generated
EXEMPT = {"CHANGELOG.md", "tests/test_no_history.py", "docs/results-index.md"}
DATA_SUFFIXES = (".json", ".jsonl", ".csv")  # manifests' git_commit fields are provenance
ISSUE = re.compile(r"\bissues? #?[0-9]+", re.IGNORECASE)
HEX = re.compile(r"(?<![0-9A-Za-z_])[0-9a-f]{7,40}(?![0-9A-Za-z_])")
# Wording that places the text in the work's own timeline (each phrase occurred in the old text).
PHRASES = ("this session", "the next session", "in this change", "until issue", "was re-run at",
           "earlier run at", "before the sharing", "since the sharing", "superseded by the re-run",
           "the robot of issue")


def tracked_texts(repo=REPO_ROOT):
    """{path: text} of every tracked text file but the exempt ones."""
    paths = subprocess.run(["git", "ls-files", "-z"], cwd=repo, check=True, capture_output=True,
                           text=True).stdout.split("\0")
    out = {}
    for path in filter(None, paths):
        if path in EXEMPT:
            continue
        try:
            with open(f"{repo}/{path}", "rb") as f:
                data = f.read()
        except FileNotFoundError:  # deleted in the working tree, not yet committed
            continue
        if b"\0" not in data:
            out[path] = data.decode("utf-8", errors="replace")
        # binary files (figures) carry no prose
    return out


def commits_among(tokens, repo=REPO_ROOT):
    """The tokens that name a commit of this repository: one `git cat-file --batch-check` for all."""
    tokens = sorted(set(tokens))
    if not tokens:
        return set()
    query = "".join(f"{t}^{{commit}}\n" for t in tokens)
    lines = subprocess.run(["git", "cat-file", "--batch-check"], cwd=repo, input=query, check=True,
                           capture_output=True, text=True).stdout.splitlines()
    return {t for t, line in zip(tokens, lines) if line.split()[1:2] == ["commit"]}


def history_mentions(texts, repo=REPO_ROOT):
    """['path:line: what'] for each issue number, history phrase and commit hash in the texts."""
    found, hashes = [], []
    for path, text in texts.items():
        def line(at):
            return text.count("\n", 0, at) + 1

        lower = text.lower()  # str.find on it: a case-blind regex is slow over 30 MB of CSV
        if "issue" in lower:
            found += [(path, line(m.start()), repr(m.group(0))) for m in ISSUE.finditer(text)]
        for phrase in PHRASES:
            at = lower.find(phrase)
            while at >= 0:
                found.append((path, line(at), f"history phrase {text[at:at + len(phrase)]!r}"))
                at = lower.find(phrase, at + 1)
        if not path.endswith(DATA_SUFFIXES):
            hashes += [(m.group(0), path, line(m.start())) for m in HEX.finditer(text)]
    named = commits_among([h for h, _, _ in hashes], repo)
    found += [(path, n, f"commit {h}") for h, path, n in hashes if h in named]
    return [f"{path}:{n}: {what}" for path, n, what in sorted(found)]


def test_no_history_in_tracked_files():
    found = history_mentions(tracked_texts())
    assert not found, ("history belongs in CHANGELOG.md; name things by what they are "
                       "(e.g. 'robot v2: body-level drive'):\n" + "\n".join(found))


def test_a_planted_mention_is_found():
    head = subprocess.run(["git", "rev-parse", "--short=9", "HEAD"], cwd=REPO_ROOT, check=True,
                          capture_output=True, text=True).stdout.strip()
    n = 16  # built, not written, so this file names no issue itself
    planted = {"envs/x.py": f'"""Drives as the robot of issue {n}."""\nX = 1  # see #12\n',
               "docs/y.md": f"Made at {head}; colour 1f77b4.\nThis session re-ran it.\n",
               "results/z/manifest.json": f'{{"git_commit": "{head}"}}\n'}
    assert history_mentions(planted) == [
        f"docs/y.md:1: commit {head}", "docs/y.md:2: history phrase 'This session'",
        f"envs/x.py:1: 'issue {n}'", "envs/x.py:1: history phrase 'the robot of issue'"]

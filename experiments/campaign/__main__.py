"""The re-make of every committed result: `python -m experiments.campaign {status,run}`
(make reproduce-status, make reproduce-all).

    python -m experiments.campaign status                 # what is done, what is pending, time left
    python -m experiments.campaign run                    # every piece not done, in order
    python -m experiments.campaign run --commit-to ../main --sync
        # run here (a clean clone), commit each finished piece's results into ../main, and before
        # each piece take ../main's newest commit (it must keep today's training-code digest)

The pieces and their order: experiments/campaign/plan.py. Each piece is one command; it is done
when its manifests are fresh (experiments/common/results_index.py), so `run` resumes after a stop,
on a new machine too. A piece's results are committed as it lands (never its checkpoints), with
results/pending.txt and docs/results-index.md brought up to date in the same commit. A failed
piece stops the run, naming it; so does a change of the training code under it.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time

from experiments.campaign.plan import PIECES, measured_estimate
from experiments.common.provenance import add_allow_dirty_argument, refuse_dirty_tree
from experiments.common import results_index as index

ROOT = index.ROOT
CHECKPOINTS_ENV = "HTRON_CHECKPOINTS"  # experiments/paper/settings.py's (not imported here: it starts JAX)


def _manifest(root, path):
    try:
        with open(os.path.join(root, path)) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def is_done(piece, root=ROOT, code=None) -> bool:
    """Every manifest of the piece exists and is fresh (and, for the tuning, the table took it)."""
    code = code or index.tree_fingerprint(root)
    for path in piece.manifests:
        m = _manifest(root, path)
        if m is None or index.status(m, code) != "fresh" or m.get("complete", True) is not True:
            return False  # missing, stale, or a bench's record of a run that stopped part-way
        config = m.get("config", {})
        if any(config.get(k) != v for k, v in piece.config_has):
            return False
    if piece.takes_choices:
        from experiments.study.tune import choices_taken

        here = os.getcwd()
        try:
            os.chdir(root)  # the study's paths are relative to the checkout
            return choices_taken()
        except (OSError, ValueError, KeyError):
            return False
        finally:
            os.chdir(here)
    return True


def estimates(root=ROOT, code=None) -> tuple:
    """([(index, piece, done, seconds)], scale, pieces it came from): a done piece's own wall
    time, a pending one's estimate scaled by how long the done ones took against theirs (a
    measured correction, once at least 5 are done), unless it was measured at today's code.
    Once a piece of its own step is done, a pending piece takes that step's ratio instead: the
    benches and the training pieces were estimated on different runs, and are off by different factors."""
    code = code or index.tree_fingerprint(root)
    rows = [(i, piece, is_done(piece, root, code)) for i, piece in enumerate(PIECES, 1)]
    took = {i: measured_estimate(p, root, True) for i, p, done in rows if done}  # each manifest read once
    old = [(p.step, took[i], p.estimate_s) for i, p, done in rows if done and not p.measured_today]
    scale = sum(t for _, t, _ in old) / sum(e for _, _, e in old) if len(old) >= 5 else 1.0
    per_step = {}
    for step, t, e in old:
        per_step.setdefault(step, []).append((t, e))
    step_scale = {step: sum(t for t, _ in pairs) / sum(e for _, e in pairs) for step, pairs in per_step.items()}

    def seconds(p):
        return p.estimate_s if p.measured_today else step_scale.get(p.step, scale) * p.estimate_s

    return [(i, p, done, took[i] if done else seconds(p)) for i, p, done in rows], scale, len(old)


def pending_pieces(root=ROOT, code=None) -> list:
    """The pieces not done yet, with their estimates: the results index's "Not made yet"."""
    rows, _, _ = estimates(root, code)
    return [dict(piece=p.name, command="python -m " + " ".join(p.argv), minutes=s / 60) for _, p, done, s in rows if not done]


def status_lines(root=ROOT) -> list:
    """One line per piece, done or pending, and the time left."""
    code = index.tree_fingerprint(root)
    rows, scale, n_scaled = estimates(root, code)
    n_done = sum(done for _, _, done, _ in rows)
    lines = [f"{i:2d}. step {p.step}  {'done   ' if done else 'pending'}  {p.name:<40s} "
             f"{'took' if done else '~'}{s / 60:5.0f} min  python -m {' '.join(p.argv)}" for i, p, done, s in rows]
    left = sum(s for _, _, done, s in rows if not done)
    first = next((p.name for _, p, done, _ in rows if not done), None)
    how = (f"the plan's older estimates x what the done pieces of their step took against theirs, or x {scale:.2f}, "
           f"the ratio of all {n_scaled}" if n_scaled >= 5 else "the estimates of experiments/campaign/plan.py")
    lines.append(f"{n_done} of {len(PIECES)} pieces done at training code {code}; "
                 f"{len(PIECES) - n_done} pending, about {left / 3600:.1f} h on 2 cores ({how})"
                 f"{f'; next: {first}' if first else ''}")
    return lines


def _git(repo, *args, check=True):
    for attempt in range(20):  # another git in the same repository holds its lock for a moment
        out = subprocess.run(["git", *args], cwd=repo, capture_output=True, text=True)
        if out.returncode == 0 or "index.lock" not in out.stderr:
            break
        time.sleep(3)
    if check and out.returncode != 0:
        raise RuntimeError(f"git {' '.join(args)} in {repo}: {out.stderr.strip()}")
    return out.stdout.strip()


def _own_code() -> str:
    """The campaign's own code as it is on disk now."""
    folder = os.path.dirname(os.path.abspath(__file__))
    return "".join(open(os.path.join(folder, f)).read() for f in sorted(os.listdir(folder)) if f.endswith(".py"))


def sync(source):
    """Take `source`'s newest commit here (this clone commits nothing of its own); refuses when
    the training code moved, since the campaign runs at one digest. When the campaign's own code
    changed, the run starts again as itself, so that the new plan and runner apply."""
    before, own = index.tree_fingerprint(ROOT), _own_code()
    _git(ROOT, "fetch", "-q", os.path.abspath(source), "HEAD")
    _git(ROOT, "reset", "-q", "--hard", "FETCH_HEAD")
    after = index.tree_fingerprint(ROOT)
    if after != before:
        sys.exit(f"campaign: the training code moved from {before} to {after} in {source}: the re-make runs at "
                 "one digest (envs/ and htron_jax/ stay as they are until it ends)")
    if _own_code() != own:
        print("campaign: its own code changed with the sync; starting again with it", flush=True)
        os.execv(sys.executable, [sys.executable, "-m", "experiments.campaign", *sys.argv[1:]])


def _stale_folders(root, folder, code):
    """Sub-folders of `folder` whose manifest is not fresh: results no command of today makes."""
    out = []
    for path in index.manifest_paths():
        if path.startswith(folder + "/") and os.path.dirname(path) != folder:
            m = _manifest(root, path)
            if m is not None and index.status(m, code) != "fresh":
                out.append(os.path.dirname(path))
    return sorted(set(out))


def land(piece, target, wall_s):
    """Copy the piece's results into `target` (another checkout, or this one), prune and retire
    what no command makes any more, update the pending list and the index doc there, and commit
    exactly those paths."""
    target = os.path.abspath(target)
    code = index.tree_fingerprint(ROOT)
    paths = list(piece.paths())
    gone = [p for folder in piece.prune for p in _stale_folders(ROOT, folder, code)] + \
        [p for p in piece.retire if os.path.exists(os.path.join(ROOT, p))]
    for p in gone:
        full = os.path.join(ROOT, p)
        shutil.rmtree(full) if os.path.isdir(full) else os.remove(full)
    if target != ROOT:
        for p in paths:
            src, dst = os.path.join(ROOT, p), os.path.join(target, p)
            if os.path.isdir(src):
                shutil.copytree(src, dst, dirs_exist_ok=True, ignore=shutil.ignore_patterns("checkpoints"))
            elif os.path.exists(src):
                os.makedirs(os.path.dirname(dst), exist_ok=True)
                shutil.copy2(src, dst)
        for p in gone:
            full = os.path.join(target, p)
            if os.path.isdir(full):
                shutil.rmtree(full)
            elif os.path.exists(full):
                os.remove(full)
    if target == ROOT:
        refresh_index()
    else:  # the other checkout's own code computes its index
        python = os.path.join(target, ".venv", "bin", "python")
        subprocess.run([python if os.path.exists(python) else sys.executable, "-m", "experiments.campaign", "index"],
                       cwd=target, check=True)
    _git(target, "add", "-A", "--", *paths, *gone, index.PENDING, index.INDEX_DOC)
    staged = _git(target, "diff", "--cached", "--name-only", "--", *paths, *gone, index.PENDING, index.INDEX_DOC)
    if not staged:
        print(f"campaign: {piece.name}: nothing new to commit in {target}", flush=True)
        return
    _git(target, "commit", "-q", "-m", f"results: {piece.name}, re-made at training code {code} "
         f"({wall_s / 60:.0f} min; python -m {' '.join(piece.argv)})", "--", *paths, *gone, index.PENDING,
         index.INDEX_DOC)
    print(f"campaign: committed {piece.name} in {target}: {len(staged.splitlines())} files", flush=True)
    regenerate_docs(piece, target)


DOCS = ("README.md", "docs")


def regenerate_docs(piece, target):
    """`make docs` in `target` after a landing, committing the pages it rewrote. A page with
    uncommitted edits there is left out (someone is editing it). A failure is reported and the
    campaign goes on: the results are committed, and the generator is fixed beside it."""
    if not os.path.isdir(os.path.join(target, "experiments", "docs")):
        return  # not a checkout of this project (a test's repository)
    edited = set(_git(target, "diff", "--name-only", "--", *DOCS).splitlines())
    python = os.path.join(target, ".venv", "bin", "python")
    made = subprocess.run([python if os.path.exists(python) else sys.executable, "-m", "experiments.docs"],
                          cwd=target, capture_output=True, text=True)
    if made.returncode != 0:
        print(f"campaign: WARNING: make docs failed after {piece.name}; the docs are not regenerated:\n"
              f"{made.stderr.strip()[-2000:]}", flush=True)
        return
    rewritten = [p for p in _git(target, "diff", "--name-only", "--", *DOCS).splitlines() if p not in edited]
    if rewritten:
        _git(target, "add", "--", *rewritten)
        _git(target, "commit", "-q", "-m", f"docs: regenerated from the re-made {piece.name}", "--", *rewritten)
        print(f"campaign: docs regenerated after {piece.name}: {', '.join(rewritten)}", flush=True)


def refresh_index():
    """results/pending.txt less every result that is now fresh; docs/results-index.md rewritten."""
    code = index.today()
    fresh = {r["result"] for r in index.rows(code) if r["status"] == "fresh"}
    path = os.path.join(ROOT, index.PENDING)
    with open(path) as f:
        lines = f.readlines()
    kept = [line for line in lines if line.partition("#")[0].strip() not in fresh
            and (not line.partition("#")[0].strip() or os.path.exists(os.path.join(ROOT, line.partition("#")[0].strip())))]
    with open(path + ".tmp", "w") as f:
        f.writelines(kept)
    os.replace(path + ".tmp", path)
    index.write(check=False, pending=pending_pieces(code=code), code=code)


def run(commit_to=None, source=None, only_step=None, allow_dirty=False):
    if source and os.path.abspath(source) == ROOT:
        sys.exit("campaign: --sync takes another checkout's commits; this is that checkout")
    code = index.tree_fingerprint(ROOT)
    t_start = time.time()
    for i, piece in enumerate(PIECES, 1):
        if source:
            sync(source)
        if only_step is not None and piece.step != only_step:
            continue
        if is_done(piece, ROOT, code):
            continue
        rows, _, _ = estimates(ROOT, code)
        left = sum(s for _, _, done, s in rows if not done)
        mine = next(s for j, _, _, s in rows if j == i)
        print(f"campaign [{i}/{len(PIECES)}] step {piece.step}: {piece.name} (~{mine / 60:.0f} "
              f"min; about {left / 3600:.1f} h left in all) started {time.strftime('%H:%M:%S')}", flush=True)
        t0 = time.time()
        env = dict(os.environ)
        if piece.fresh_checkpoints:  # resumable on this machine, from scratch on a new one (its manifest says which)
            env[CHECKPOINTS_ENV] = os.path.join(ROOT, "results", "checkpoints", "fresh",
                                                re.sub(r"[^a-z0-9]+", "_", piece.name.lower()).strip("_"))
        done = subprocess.run([sys.executable, "-m", *piece.argv, *(["--allow-dirty"] if allow_dirty else [])],
                              cwd=ROOT, env=env)
        wall = time.time() - t0
        if done.returncode != 0:
            sys.exit(f"campaign: {piece.name} failed (exit {done.returncode}): python -m {' '.join(piece.argv)}")
        if not is_done(piece, ROOT, code):
            sys.exit(f"campaign: {piece.name} finished, but its manifests {list(piece.manifests)} are not fresh")
        land(piece, commit_to or ROOT, wall)
    print(f"campaign: every piece done ({(time.time() - t_start) / 3600:.1f} h this run)")


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m experiments.campaign", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("action", choices=["status", "run", "index"],
                   help="index: bring results/pending.txt and docs/results-index.md up to date (run by `run`)")
    p.add_argument("--commit-to", default=None, help="the checkout that each finished piece is committed in "
                   "(default: this one)")
    p.add_argument("--sync", action="store_true", help="before each piece, take --commit-to's newest commit here")
    p.add_argument("--step", type=int, default=None, choices=sorted({p.step for p in PIECES}),
                   help="run only this step's pieces")
    args = add_allow_dirty_argument(p).parse_args(argv)
    if args.sync and not args.commit_to:
        p.error("--sync takes its commits from --commit-to: name it")
    if args.action == "status":
        print("\n".join(status_lines()))
    elif args.action == "index":
        refresh_index()
    else:  # every piece refuses uncommitted code itself; this says so before the first one starts
        refuse_dirty_tree(args.allow_dirty, "results")
        run(args.commit_to, args.commit_to if args.sync else None, args.step, args.allow_dirty)


if __name__ == "__main__":
    main()

"""The index of every committed result (docs/results-index.md, written by `make docs`): one row per
manifest under results/, with what a reader needs to judge whether today's code made it.

A result is fresh when it was written from a clean tree, under the portable compile (the
instruction-set cap and XLA's fixed pool size), by today's training code (the digest of envs/ and
htron_jax/ that checkpoint keys use). Anything else must be named in results/pending.txt, the
one declared list of results awaiting a re-make; tests/test_results_index.py holds both sides
of that to account. Only the standard library and git: the check runs in a test without JAX."""

from __future__ import annotations

import functools
import glob
import json
import os
import tempfile

from experiments.common.portable_compile import PORTABLE_XLA_FLAGS, XLA_POOL_THREADS, compile_kind
from experiments.common import revisions
from experiments.common.fingerprint import tree_fingerprint

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
INDEX_DOC = "docs/results-index.md"
PENDING = "results/pending.txt"
SKIP = ("/quick/", "/checkpoints/", "/mjx/")  # smoke runs, resumable state, another engine's tree
COMMITTED_QUICK = ("results/quick/calibrated/fig2/",)  # the one smoke run committed (a newcomer's check)
MISSING = "–"


def manifest_paths() -> list:
    """Every committed-result manifest: manifest*.json files, and the bench JSONs that are their own manifest."""
    paths = set(glob.glob(os.path.join(ROOT, "results", "**", "manifest*.json"), recursive=True))
    for path in glob.glob(os.path.join(ROOT, "results", "**", "*.json"), recursive=True):
        if path not in paths and _is_manifest(path):
            paths.add(path)
    rel = sorted(os.path.relpath(p, ROOT) for p in paths)
    return [p for p in rel if p.startswith(COMMITTED_QUICK) or not any(s in "/" + p for s in SKIP)]


def _is_manifest(path: str) -> bool:
    try:
        with open(path) as f:
            data = json.load(f)
    except (OSError, ValueError):
        return False
    return isinstance(data, dict) and "command" in data and "git_commit" in data


@functools.lru_cache(maxsize=None)
def training_code_at(commit: str):
    """The training-code digest of `commit`'s tree (None if git does not have it)."""
    with tempfile.TemporaryDirectory() as tmp:
        return tree_fingerprint(tmp) if revisions.tree_at(commit, tmp, ("envs", "htron_jax"), ROOT) else None


def today() -> str:
    return tree_fingerprint(ROOT)


def dirty(manifest: dict) -> bool:
    return bool(manifest.get("git_dirty")) or str(manifest.get("git_commit_at_write", "")).endswith("-dirty") \
        or bool(manifest.get("allow_dirty"))


def compile_of(manifest: dict) -> str:
    """"portable": the portable flags and XLA's pool at its fixed size, or a pool that a machine
    with that many CPUs sized alike before the size was fixed (the same bytes, tested); "pool by
    CPUs": the flags, but a pool of another size; "native": not every portable flag."""
    if compile_kind(str(manifest.get("xla_flags", ""))) != "portable":
        return "native"
    device = manifest.get("device") or {}
    pool = device.get("xla_pool_threads", device.get("cpu_count"))
    return "portable" if pool == XLA_POOL_THREADS else "pool by CPUs"


def how_trained(manifest: dict) -> str:
    resumed = manifest.get("resumed_updates")
    if resumed is None:
        return MISSING
    counts = resumed.values() if isinstance(resumed, dict) else [resumed]
    return "resumed" if any(v > 0 for v in counts) else "from scratch"


def training_code(manifest: dict):
    """The digest recorded in the manifest, else that of the commit it names."""
    commit = str(manifest.get("git_commit", "")).removesuffix("-dirty")
    return manifest.get("training_code") or (training_code_at(commit) if len(commit) >= 7 else None)


def status(manifest: dict, code_today: str) -> str:
    """"fresh", or what keeps the result from being today's: its problems joined by "; "."""
    compiled = compile_of(manifest)
    problems = [p for p, bad in (("dirty", dirty(manifest)), (f"{compiled} compile", compiled != "portable"),
                                 ("other training code", training_code(manifest) != code_today)) if bad]
    return "; ".join(problems) or "fresh"


def row(path: str, code_today: str) -> dict:
    with open(os.path.join(ROOT, path)) as f:
        m = json.load(f)
    commit = str(m.get("git_commit", "")).removesuffix("-dirty")
    code = training_code(m)
    engines = sorted({e.get("engine", MISSING) for e in m.get("engine", []) or [] if isinstance(e, dict)})
    device = m.get("device") or {}
    compiled = compile_of(m)
    return {"result": path, "command": m.get("command", MISSING), "commit": commit[:10] or MISSING,
            "training_code": code or MISSING, "compile": compiled,
            "engine": ", ".join(engines) or MISSING,
            "cpu": f"{device.get('cpu_model', MISSING)} x{device.get('cpu_count', '?')}",
            "trained": how_trained(m), "tree": "dirty" if dirty(m) else "clean",
            "date": str(m.get("date_utc", MISSING))[:10], "wall_s": m.get("wall_time_s", MISSING),
            "status": status(m, code_today)}


def rows(code_today=None) -> list:
    code = today() if code_today is None else code_today
    return [row(p, code) for p in manifest_paths()]


def pending() -> dict:
    """results/pending.txt: one result a line, `path` or `path  # note`; `#` lines are comments."""
    out = {}
    with open(os.path.join(ROOT, PENDING)) as f:
        for line in f:
            path, _, note = line.partition("#")
            if path.strip():
                out[path.strip()] = note.strip()
    return out


COLUMNS = (("result", "result"), ("command", "command"), ("commit", "commit"), ("training code", "training_code"),
           ("compile", "compile"), ("engine", "engine"), ("CPU", "cpu"), ("trained", "trained"), ("tree", "tree"),
           ("date", "date"), ("wall s", "wall_s"), ("status", "status"))


def render(all_rows: list, code_today: str, pending=()) -> str:
    """The index page; `pending`: the pieces `make reproduce-all` has still to run (name, command,
    minutes), listed with their estimates under "Not made yet"."""
    fresh = sum(r["status"] == "fresh" for r in all_rows)
    lines = ["# Results index", "",
             "Every committed result, from its manifest: the command that made it, the commit and the training code it ran.",
             f"Today's training code (envs/ and htron_jax/) has digest `{code_today}`; {fresh} of {len(all_rows)} "
             "results are fresh: clean tree, portable compile, today's training code.",
             "The others are listed in `results/pending.txt` until they are re-made (docs/reproducing.md).", "",
             "| " + " | ".join(h for h, _ in COLUMNS) + " |", "| " + " | ".join("---" for _ in COLUMNS) + " |"]
    for r in all_rows:
        lines.append("| " + " | ".join(f"`{r[k]}`" if k == "result" else str(r[k]).replace("|", "\\|")
                                       for _, k in COLUMNS) + " |")
    lines += ["", "## Not made yet", ""]
    if pending:
        hours = sum(p["minutes"] for p in pending) / 60
        lines += [f"`make reproduce-all` has {len(pending)} piece{'s' * (len(pending) != 1)} still to run, about {hours:.1f} h on 2 cores "
                  "(`make reproduce-status` says how each estimate is made):", "",
                  "| piece | command | estimate min |", "| --- | --- | --- |"]
        lines += [f"| {p['piece']} | {p['command']} | {p['minutes']:.0f} |" for p in pending]
    else:
        lines.append("`make reproduce-all` has run every piece.")
    return "\n".join(lines) + "\n\nWritten by `make docs` (experiments/common/results_index.py).\n"


def write(check: bool, pending=(), code=None) -> list:
    """Rewrite (or, with `check`, compare) docs/results-index.md; the names of what differs.
    `code`: today's training-code digest, when the caller has it (a digest reads every file)."""
    path = os.path.join(ROOT, INDEX_DOC)
    code = today() if code is None else code
    text = render(rows(code), code, pending)
    old = open(path).read() if os.path.exists(path) else None
    if old == text:
        return []
    if not check:
        with open(path + ".tmp", "w") as f:
            f.write(text)
        os.replace(path + ".tmp", path)
    return [INDEX_DOC]

"""Did this run reproduce the committed results? Each `make reproduce-*` writes into a tracked
results/ folder; at the end it compares every output file with the committed one (git HEAD), so
a user sees at once whether their machine gives our numbers and, if not, where and by how much.

    identical file     "byte-identical to the committed results"
    same numbers       a CSV or .npz whose only differences are its training-time columns or entries
                       (seconds a program trained: never the same twice), counted as reproduced
    CSV that differs   the largest absolute difference, with its file, row and column
    other file         "differs" with both sizes
    not committed      "new"
    the manifest       "manifest rewritten" (it records this run's wall time and commit)
"""

from __future__ import annotations

import csv
import io
import json
import math
import os

from experiments.common import revisions
from experiments.common.provenance import REPO_ROOT

IDENTICAL = "byte-identical to the committed results"
SAME_NUMBERS = "the same numbers; only its training-time columns differ"
TIMING = ("_train_s", "wall_time_s")  # column or entry names of measured seconds


def is_timing(name: str) -> bool:
    return name.endswith(TIMING)


def committed_bytes(rel: str, repo: str = REPO_ROOT):
    """The file `rel` (repo-relative) as committed at HEAD, or None if HEAD has no such file."""
    return revisions.file_at("HEAD", rel, repo)


def _number(text):
    try:
        x = float(text)
    except ValueError:
        return None
    return x if math.isfinite(x) else None


def csv_difference(old: bytes, new: bytes) -> str:
    """Where two CSVs differ: the largest absolute difference of a numeric cell and where it is;
    added or removed columns, a changed row count or a text cell are named as such. Columns are
    matched by name, so a table that gained columns still says whether its old numbers moved."""
    a = list(csv.reader(io.StringIO(old.decode())))
    b = list(csv.reader(io.StringIO(new.decode())))
    if not a or not b:
        return f"differs: {'no header committed' if not a else 'no header now'}"
    parts = []
    if a[0] != b[0]:
        added = [c for c in b[0] if c not in a[0]]
        removed = [c for c in a[0] if c not in b[0]]
        parts.append("the columns changed" + (f"; added {added}" if added else "") + (f"; removed {removed}" if removed else "")
                     + ("" if added or removed else "; same names, another order"))
    if len(a) != len(b):
        return "differs: " + "; ".join(parts + [f"{len(a) - 1} rows committed, {len(b) - 1} now"])
    shared = [(name, a[0].index(name), b[0].index(name)) for name in a[0] if name in b[0]]
    worst, text = None, None
    for row, (ra, rb) in enumerate(zip(a[1:], b[1:]), 1):
        if len(ra) != len(a[0]) or len(rb) != len(b[0]):
            text = text or (row, "(row length)", str(len(ra)), str(len(rb)))
            continue
        for name, i, j in shared:
            x, y = ra[i], rb[j]
            if x == y or is_timing(name):
                continue
            nx, ny = _number(x), _number(y)
            if nx is None or ny is None:
                text = text or (row, name, x, y)
            elif worst is None or abs(nx - ny) > worst[0]:
                worst = (abs(nx - ny), row, name, x, y)
    if worst is not None:
        d, row, name, x, y = worst
        parts.append(f"largest absolute difference {d:.6g} at row {row}, column {name!r} ({x} committed, {y} now)")
    if text is not None:
        row, name, x, y = text
        parts.append(f"first text difference at row {row}, column {name!r} ({x!r} committed, {y!r} now)")
    if a[0] != b[0] and worst is None and text is None:
        parts.append("every shared column identical")
    if not parts and any(is_timing(name) for name in a[0]):
        return SAME_NUMBERS
    return "differs: " + "; ".join(parts) if parts else "differs (same values, other bytes)"


def npz_difference(old: bytes, new: bytes) -> str:
    """Where two .npz files differ: the arrays whose values differ, training-time entries aside."""
    import numpy as np

    with np.load(io.BytesIO(old)) as a, np.load(io.BytesIO(new)) as b:
        if set(a.files) != set(b.files):
            return f"differs: other arrays ({len(a.files)} committed, {len(b.files)} now)"
        moved = [k for k in a.files if not is_timing(k) and (a[k].shape != b[k].shape or a[k].tobytes() != b[k].tobytes())]
    if moved:
        return f"differs: {len(moved)} arrays, first {moved[0]!r}"
    return "the same numbers; only its training-time entries differ"


def compare_file(path: str, repo: str = REPO_ROOT, is_manifest: bool = False) -> str:
    """One line: how the file at `path` compares with its committed version."""
    rel = os.path.relpath(os.path.abspath(path), os.path.abspath(repo))
    if not os.path.exists(path):
        return "missing (the manifest lists it; this run did not write it)"
    if rel.startswith(".."):
        return "new (outside the repository)"
    old = committed_bytes(rel, repo)
    if old is None:
        return "new (not in the committed results)"
    with open(path, "rb") as f:
        new = f.read()
    if new == old:
        return IDENTICAL
    if is_manifest:
        return "manifest rewritten (it records this run's wall time and commit)"
    if path.endswith(".csv"):
        return csv_difference(old, new)
    if path.endswith(".npz"):
        return npz_difference(old, new)
    return f"differs ({len(old)} bytes committed, {len(new)} now)"


def report(folder: str, manifest: str = "manifest.json", repo: str = REPO_ROOT, echo=print) -> dict:
    """Compare the outputs that `folder/manifest` lists, and the manifest itself, with git HEAD;
    print one line per file and a verdict. Returns {repo-relative path: line}."""
    with open(os.path.join(folder, manifest)) as f:
        outputs = json.load(f).get("outputs", [])
    # outputs are named relative to the folder (or, by provenance.manifest, to the repository)
    paths = [o if os.path.isabs(o) or not os.path.exists(os.path.join(folder, o)) and
             os.path.exists(os.path.join(repo, o)) else os.path.join(folder, o) for o in outputs]
    lines = {}
    for path in [*paths, os.path.join(folder, manifest)]:
        shown = os.path.relpath(os.path.abspath(path), os.path.abspath(repo))
        lines[shown] = compare_file(path, repo, is_manifest=path.endswith(manifest))
    data = [v for k, v in lines.items() if not k.endswith(manifest)]
    same, numbers = sum(v == IDENTICAL for v in data), sum(v.startswith("the same numbers") for v in data)
    echo(f"Compared with the committed results (git HEAD): {same} of {len(data)} outputs byte-identical"
         + (f", {numbers} more with the same numbers (only their training times differ)" if numbers else ""))
    for shown, line in lines.items():
        echo(f"  {shown}: {line}")
    return lines

"""The verdict cut into slices that each fit in a piece of the re-make (experiments/campaign): a
slice trains one group of methods (the paper's six, or those added by amendments: SAC) over a
set of cells ("120": the five 120-episode cells; "budget"; "all") and a range of seeds, and
commits what the tables need: its per-seed rows and, for the prefix check of amendment 8, the
first 120 episodes' returns of the fig2/goal and budget cells. `--assemble` puts the slices
together into the verdict folder, byte for byte what one uncut run writes (split invariance:
a run's numbers do not depend on the seeds trained beside it; tests/test_verdict_slices.py).

    python -m experiments.verdict --slice added --cells budget --seeds 0-1
    python -m experiments.verdict --assemble
"""

from __future__ import annotations

import csv
import dataclasses
import glob
import io
import json
import os
import time

import numpy as np

from experiments.common.provenance import atomic_write_csv, atomic_write_json, manifest
from experiments.sweeps.runner import per_episode
from experiments.verdict import readout
from htron_jax import registry

GROUPS = ("paper", "added")
CELL_SETS = ("all", "120", "budget")
FOLDER = "slices"
PREFIX_CELLS = ("fig2/goal", "budget")


def name_of(group: str, cell_set: str, seeds) -> str:
    return f"{group}_{cell_set}_seeds_{min(seeds)}-{max(seeds)}"


def in_group(method: str, group: str) -> bool:
    return (method in registry.names(in_paper=False)) == (group == "added")


def slice_cells(cells, group: str, cell_set: str, seeds) -> list:
    """`cells` restricted to the group's methods and the set's cells, every spec on `seeds`."""
    if group not in GROUPS or cell_set not in CELL_SETS:
        raise ValueError(f"a slice is one of {GROUPS} x {CELL_SETS}, got {group!r} x {cell_set!r}")
    out = []
    for cell in cells:
        if (cell_set == "120" and cell.name == "budget") or (cell_set == "budget" and cell.name != "budget"):
            continue
        specs = tuple(dataclasses.replace(s, seeds=tuple(seeds)) for s in cell.specs if in_group(s.method, group))
        if specs:
            out.append(dataclasses.replace(cell, specs=specs))
    return out


def prefix_rows(results: dict, episodes: int) -> list:
    """Per (cell, method, seed) of PREFIX_CELLS: the first `episodes` training returns, as text."""
    rows = []
    for name in PREFIX_CELLS:
        for r in results.get(name, ()):
            ret = per_episode(r, "return")[:, :episodes]
            rows += [dict(cell=name, method=r.spec.method, seed=int(seed), returns=" ".join(repr(float(x)) for x in ret[i]))
                     for i, seed in enumerate(r.spec.seeds)]
    return rows


def prefix_check_of_rows(rows: list, episodes: int) -> dict:
    """readout.prefix_check from prefix_rows: per method in both cells, the largest |return
    difference| over seeds and the first `episodes` episodes."""
    returns = {(r["cell"], r["method"], int(r["seed"])): np.array([float(x) for x in r["returns"].split()]) for r in rows}
    out = {}
    for (cell, method, seed), long in sorted(returns.items()):
        short = returns.get(("fig2/goal", method, seed))
        if cell == "budget" and short is not None:
            out[method] = max(out.get(method, 0.0), float(np.max(np.abs(long[:episodes] - short[:episodes]))))
    ordered = {m: out[m] for m in dict.fromkeys(r["method"] for r in rows if r["cell"] == "budget") if m in out}
    return {"episodes": episodes, "max_abs_return_difference": ordered,
            "identical": bool(ordered) and all(v == 0.0 for v in ordered.values())}


def write_slice(folder, name, cells, results, size, engine, by_program, t0, config):
    """folder/slices/<name>/: per_seed.csv, prefix.csv and manifest.json of one trained slice."""
    out = os.path.join(folder, FOLDER, name)
    rows = [row for cell in cells for row in readout.per_seed_rows(cell, results[cell.name], size["last"])]
    atomic_write_csv(os.path.join(out, "per_seed.csv"), rows)
    prefix = prefix_rows(results, size["updates"])
    outputs = ["per_seed.csv"]
    if prefix:
        atomic_write_csv(os.path.join(out, "prefix.csv"), prefix)
        outputs.append("prefix.csv")
    atomic_write_json(os.path.join(out, "manifest.json"), manifest(
        config={**config, "slice": name, "cells": [cell.name for cell in cells],
                "run_keys": {f"{cell.name}/{s.method}": s.key() for cell in cells for s in cell.specs}},
        seeds=sorted({s for cell in cells for spec in cell.specs for s in spec.seeds}), wall_time_s=time.time() - t0,
        engine=engine, train_wall_time_s={n: round(r[0].wall_time_s, 2) for n, r in by_program.items()},
        resumed_updates={n: r[0].resumed_from for n, r in by_program.items()}, outputs=outputs))
    return out


def _csv_lines(path):
    with open(path, newline="") as f:
        text = f.read().splitlines()
    return text[0], text[1:]


def assemble_rows(folder, cells, seeds) -> tuple:
    """(per_seed.csv's text, prefix rows, the slices used, groups left out): every slice under
    folder/slices/, in the uncut run's row order. A group must cover every seed of every cell it
    trains exactly once; the added methods' group may be absent or partial, and is then left out
    (pending), never half-read."""
    header, lines, used = None, {}, []
    prefix = []
    for path in sorted(glob.glob(os.path.join(folder, FOLDER, "*", "per_seed.csv"))):
        head, body = _csv_lines(path)
        if header not in (None, head):
            raise ValueError(f"{path}: its columns differ from the other slices'")
        header = head
        used.append(os.path.relpath(os.path.dirname(path), folder))
        for line in body:
            row = next(csv.DictReader(io.StringIO(head + "\n" + line)))
            key = (row["cell"], row["method"], row["read"], int(row["seed"]))
            if key in lines:
                raise ValueError(f"{path}: {key} is in two slices")
            lines[key] = line
        prefix_path = os.path.join(os.path.dirname(path), "prefix.csv")
        if os.path.exists(prefix_path):
            with open(prefix_path, newline="") as f:
                prefix += list(csv.DictReader(f))
    if header is None:
        raise ValueError(f"{folder}/{FOLDER}/ has no slices: train them with --slice")
    out, left_out = [], []
    for group in GROUPS:
        want = [(cell.name, s.method, label, seed) for cell in cells for s in cell.specs if in_group(s.method, group)
                for label, _ in cell.reads for seed in seeds]
        missing = [k for k in want if k not in lines]
        if missing and group == "paper":
            raise ValueError(f"the paper's slices miss {len(missing)} rows, e.g. {missing[:3]}")
        if missing:
            left_out.append(group)
    order = []
    for cell in cells:  # the uncut run's order: cell, method (spec order), read, seed
        for s in cell.specs:
            if "added" in left_out and in_group(s.method, "added"):
                continue
            order += [(cell.name, s.method, label, seed) for label, _ in cell.reads for seed in seeds]
    text = "\n".join([header] + [lines[k] for k in order]) + "\n"
    methods_in = {(k[0], k[1]) for k in order}
    prefix = [r for r in prefix if (r["cell"], r["method"]) in methods_in]
    return text, prefix, used, left_out


def assemble(folder, cells, size, write_outputs, config):
    """Write the verdict folder from its slices (write_outputs: the CLI's tables and manifest, and
    per_seed.csv after the tables, so a read-out that fails leaves the folder as it was)."""
    t0 = time.time()
    text, prefix, used, left_out = assemble_rows(folder, cells, size["seeds"])
    rows = readout.per_seed_of_text(text, os.path.join(folder, FOLDER, "*", "per_seed.csv"))
    check = prefix_check_of_rows(prefix, size["updates"])
    kept = [dataclasses.replace(cell, specs=tuple(s for s in cell.specs if not ("added" in left_out
                                                                                and in_group(s.method, "added"))))
            for cell in cells]
    slices = {}
    for name in used:
        with open(os.path.join(folder, name, "manifest.json")) as f:
            m = json.load(f)
        slices[name] = {"git_commit": m.get("git_commit"), "training_code": m.get("training_code"),
                        "wall_time_s": m.get("wall_time_s")}
    return write_outputs(folder, kept, rows, check, t0, {**config, "with_added": "added" not in left_out,
                                                          "assembled_from": slices, "left_out": left_out})

"""Render the marked blocks of README.md and docs/*.md from the committed results files.

A block is the text between `<!-- BEGIN GENERATED: name -->` and `<!-- END GENERATED: name -->`;
its table is described once in `experiments.docs.blocks.BLOCKS`. Only the standard library is
used, so the check runs in a test without importing JAX.
"""

from __future__ import annotations

import csv
import dataclasses
import glob
import json
import math
import os
import re
import string
from typing import Optional, Tuple, Union

from experiments.common.portable_compile import compile_kind

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DOC_FILES = ("README.md", "docs/*.md")
BLOCK_RE = re.compile(r"(<!-- BEGIN GENERATED: (?P<name>[\w.-]+) -->\n)(?P<body>.*?)(<!-- END GENERATED: (?P=name) -->)",
                      re.S)
MISSING = "–"  # a cell whose value is empty or NaN (e.g. steps to goal where nothing reached it)


@dataclasses.dataclass(frozen=True)
class Table:
    """One generated table. Templates are `str.format` strings over a row's fields (dotted
    paths reach into JSON objects); `!l` gives a field's display label (`blocks.labels()`); a format
    ending in `P` prints a fraction as a percentage (`{rate:.1P}` -> 12.5)."""

    source: Union[str, Tuple[Tuple[str, str], ...]]  # a CSV/JSON file, or (key, JSON file) pairs: one row each
    columns: Tuple[Tuple[str, str], ...]  # (header, template); with `pivot`, the row labels'
    rows: Optional[str] = None  # JSON: dotted path to a list of rows or a dict of rows (keys: `key`; "": the file)
    where: Tuple[Tuple[str, Tuple[str, ...]], ...] = ()  # keep rows whose field is one of the values
    pivot: Optional[tuple] = None  # (field, ((value, header[, cell]), ...), cell): one column per value
    transpose: Tuple[str, ...] = ()  # (label header, value header): one row, each column a table row
    note: str = ""  # a sentence printed under the table, before the source line
    sort: str = ""  # a numeric field to order the rows by (JSON objects keep their keys' order)


def _missing(value) -> bool:
    if value is None or value == "":
        return True
    try:
        return math.isnan(float(value))
    except (TypeError, ValueError):
        return str(value).lower() == "nan"


def lookup(row, path: str, _full: str = ""):
    """`row['a']['b']` for 'a.b' (a list index is a number). Keys may contain dots themselves
    ('0.001', 'htron_goal env.step'): the longest key that matches wins at each level."""
    parts = path.split(".")
    for i in range(len(parts), 0, -1):
        key, rest = ".".join(parts[:i]), ".".join(parts[i:])
        if isinstance(row, dict) and key in row:
            value = row[key]
        elif isinstance(row, list) and key.isdigit() and int(key) < len(row):
            value = row[int(key)]
        else:
            continue
        if not rest:
            return value
        try:
            return lookup(value, rest, _full or path)
        except KeyError:
            continue
    raise KeyError(_full or path)


class _Formatter(string.Formatter):
    def __init__(self, labels):
        super().__init__()
        self.labels = labels

    def get_field(self, field_name, args, kwargs):
        return lookup(kwargs, field_name), field_name

    def convert_field(self, value, conversion):
        if conversion == "l":
            return self.labels.get(str(value), value)
        return super().convert_field(value, conversion)

    def format_field(self, value, spec):
        if _missing(value):
            return MISSING
        if spec.endswith("P"):
            return format(100.0 * float(value), spec[:-1] + "f")
        if spec and spec[-1] in "eEfFgGdn%":
            number = float(value)
            return format(int(round(number)) if spec[-1] in "dn" else number, spec)
        if isinstance(value, bool) or str(value) in ("True", "False"):
            return "yes" if str(value) == "True" else "no"
        return format(value, spec)


def _load(path: str):
    full = os.path.join(ROOT, path)
    if not os.path.exists(full):
        raise FileNotFoundError(f"results file {path!r} does not exist")
    with open(full, newline="") as f:
        return list(csv.DictReader(f)) if path.endswith(".csv") else json.load(f)


def table_rows(table: Table) -> list:
    """The rows of `table`'s source(s), filtered by `where`."""
    if isinstance(table.source, tuple):
        rows = [dict(_load(path), key=key, _dir=os.path.dirname(path) + "/") for key, path in table.source]
        for row in rows:  # did the run load or resume training checkpoints? (unknown where not recorded)
            resumed = row.get("resumed_updates")
            counts = resumed.values() if isinstance(resumed, dict) else [resumed]  # per run, or one program's
            row["_resumed"] = None if resumed is None else any(v > 0 for v in counts)
            row["_compile"] = compile_kind(str(row.get("xla_flags", "")))
    else:
        data = _load(table.source)
        if table.rows:
            data = lookup(data, table.rows)
        if isinstance(data, dict) and table.rows is not None:
            rows = [dict(v, key=k) if isinstance(v, dict) else {"key": k, "value": v} for k, v in data.items()]
        else:
            rows = data if isinstance(data, list) else [data]
    for field, allowed in table.where:
        rows = [r for r in rows if str(lookup(r, field)) in allowed]
    return sorted(rows, key=lambda r: float(lookup(r, table.sort))) if table.sort else rows


def _line(cells) -> str:
    return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"


def render_table(name: str, table: Table, labels: dict) -> str:
    """The Markdown of block `name`: the table, its note and the file(s) it comes from."""
    fmt = _Formatter(labels)
    rows = table_rows(table)
    if not rows:
        raise ValueError(f"block {name!r}: no rows in {table.source!r} match {table.where!r}")

    def cell(template, row):
        try:
            fields = [f for _, f, _, _ in fmt.parse(template) if f]
            if fields and all(_missing(lookup(row, f)) for f in fields):
                return MISSING  # e.g. steps to goal where no episode reached it
            return fmt.format(template, **row)
        except KeyError as e:
            raise KeyError(f"block {name!r}: field {e.args[0]!r} is not in {table.source!r}") from None

    if table.transpose:
        if len(rows) != 1:
            raise ValueError(f"block {name!r}: a transposed table needs one row, got {len(rows)}")
        header, body = table.transpose, [(h, cell(t, rows[0])) for h, t in table.columns]
    elif table.pivot is not None:
        field, pivot_columns, template = table.pivot
        grouped = {}
        for row in rows:
            label = tuple(cell(t, row) for _, t in table.columns)
            grouped.setdefault(label, {})[str(lookup(row, field))] = row
        header = tuple(h for h, _ in table.columns) + tuple(c[1] for c in pivot_columns)
        cells = [(c[0], c[2] if len(c) > 2 else template) for c in pivot_columns]  # (value, header[, template])
        body = [label + tuple(cell(t, by[v]) if v in by else MISSING for v, t in cells)
                for label, by in grouped.items()]
    else:
        header = tuple(h for h, _ in table.columns)
        body = [tuple(cell(t, row) for _, t in table.columns) for row in rows]
    lines = [_line(header), _line(["---"] * len(header))] + [_line(r) for r in body]
    sources = [p for _, p in table.source] if isinstance(table.source, tuple) else [table.source]
    origin = ("From " + ", ".join(f"`{s}`" for s in sources) if len(sources) <= 4
              else "From the manifest in each row's folder")
    footer = (table.note + " " if table.note else "") + origin + " by `make docs`."
    return "\n".join(lines) + "\n\n" + footer + "\n"


def doc_paths() -> list:
    paths = []
    for pattern in DOC_FILES:
        paths += sorted(glob.glob(os.path.join(ROOT, pattern)))
    return paths


def regenerate(text: str, blocks: dict, labels: dict, path: str = "") -> Tuple[str, list]:
    """`text` with every marked block re-rendered, and the names of the blocks that changed."""
    changed = []

    def replace(match):
        name = match.group("name")
        if name not in blocks:
            raise KeyError(f"{path}: block {name!r} is not in experiments/docs/blocks.py; known: {sorted(blocks)}")
        body = render_table(name, blocks[name], labels)
        if body != match.group("body"):
            changed.append(name)
        return match.group(1) + body + match.group(4)

    begins = text.count("<!-- BEGIN GENERATED:")
    new = BLOCK_RE.sub(replace, text)
    if begins != len(BLOCK_RE.findall(text)):
        raise ValueError(f"{path}: a BEGIN GENERATED marker has no matching END GENERATED marker")
    return new, changed


def run(blocks: dict, labels: dict, check: bool) -> int:
    """Rewrite (or, with `check`, compare) every doc file; 1 if a block differs in check mode."""
    stale = []
    for path in doc_paths():
        with open(path) as f:
            text = f.read()
        rel = os.path.relpath(path, ROOT)
        new, changed = regenerate(text, blocks, labels, rel)
        stale += [f"{rel}: {name}" for name in changed]
        if changed and not check:
            tmp = path + ".tmp"
            with open(tmp, "w") as f:
                f.write(new)
            os.replace(tmp, path)
    for item in stale:
        print(("out of date: " if check else "rewrote: ") + item)
    return 1 if (check and stale) else 0

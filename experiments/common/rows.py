"""A results CSV back into typed rows: what a read-out-only path reads instead of re-training."""

from __future__ import annotations

import csv
import io

BOOL = {"True": True, "False": False}


def load_rows(path: str, types: dict) -> list:
    """The CSV's rows as dicts, each column converted by `types` (column -> callable; str if absent)."""
    with open(path, newline="") as f:
        return rows_of_text(f.read(), types, path)


def rows_of_text(text: str, types: dict, source: str = "the text") -> list:
    """load_rows on a CSV held in memory (named `source` in errors), for rows not yet written."""
    rows = list(csv.DictReader(io.StringIO(text, newline="")))
    if not rows:
        raise ValueError(f"load_rows: {source} has no rows")
    return [{k: types.get(k, str)(v) for k, v in row.items()} for row in rows]

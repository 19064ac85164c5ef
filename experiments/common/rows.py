"""A results CSV back into typed rows: what a read-out-only path reads instead of re-training."""

from __future__ import annotations

import csv

BOOL = {"True": True, "False": False}


def load_rows(path: str, types: dict) -> list:
    """The CSV's rows as dicts, each column converted by `types` (column -> callable; str if absent)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"load_rows: {path} has no rows")
    return [{k: types.get(k, str)(v) for k, v in row.items()} for row in rows]

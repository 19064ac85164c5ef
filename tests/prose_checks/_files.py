"""Where the prose checks read: the repository root and its committed files."""

from __future__ import annotations

import csv
import json
import os


ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _rows(rel):
    with open(os.path.join(ROOT, rel), newline="") as f:
        return list(csv.DictReader(f))


def _bench(name):
    with open(os.path.join(ROOT, f"results/bench/{name}.json")) as f:
        return json.load(f)

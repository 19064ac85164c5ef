"""The results index (experiments/common/results_index.py): every committed result is fresh (clean
tree, portable compile, today's training code) or named in results/pending.txt, and that list names
only results that exist and are not fresh; docs/results-index.md is up to date. Standard library only."""

from __future__ import annotations

import pytest

from experiments.common import results_index as ri


@pytest.fixture(scope="module")
def rows():
    return {r["result"]: r for r in ri.rows()}


def test_every_result_is_fresh_or_declared_pending(rows):
    pending = ri.pending()
    undeclared = {p: r["status"] for p, r in rows.items() if r["status"] != "fresh" and p not in pending}
    assert not undeclared, f"results not made by today's clean code, and not in {ri.PENDING}: {undeclared}"


def test_the_pending_list_names_only_results_that_exist_and_are_not_fresh(rows):
    pending = ri.pending()
    missing = sorted(set(pending) - set(rows))
    assert not missing, f"{ri.PENDING} names results that are not committed: {missing}"
    fresh = sorted(p for p in pending if rows[p]["status"] == "fresh")
    assert not fresh, f"{ri.PENDING} names results that are fresh now: take them off: {fresh}"


def test_the_index_doc_is_up_to_date():
    from experiments.campaign.__main__ import pending_pieces

    assert ri.write(check=True, pending=pending_pieces()) == [], "run `make docs`"


def test_status_names_each_problem(monkeypatch):
    code = "c" * 16
    monkeypatch.setattr(ri, "training_code_at", lambda commit: code)
    good = {"command": "python -m experiments.paper fig2", "git_commit": "a" * 40, "git_dirty": False,
            "xla_flags": " ".join(ri.PORTABLE_XLA_FLAGS), "device": {"xla_pool_threads": ri.XLA_POOL_THREADS, "cpu_count": 16}}
    assert ri.status(good, code) == "fresh"
    assert ri.status({**good, "git_dirty": True}, code) == "dirty"
    assert ri.status({**good, "allow_dirty": True}, code) == "dirty"
    assert ri.status({**good, "git_commit_at_write": "b" * 40 + "-dirty"}, code) == "dirty"
    assert ri.status({**good, "xla_flags": ""}, code) == "native compile"
    assert ri.status({**good, "xla_flags": ri.PORTABLE_XLA_FLAGS[0]}, code) == "native compile"  # YNNPACK on
    assert ri.status({**good, "device": {"cpu_count": 4}}, code) == "pool by CPUs compile"
    assert ri.status({**good, "device": {"cpu_count": 2}}, code) == "fresh"  # a 2-CPU pool before it was fixed
    assert ri.status(good, "d" * 16) == "other training code"
    assert ri.status({**good, "training_code": "d" * 16}, "d" * 16) == "fresh"  # a recorded digest wins


def test_the_index_lists_the_pieces_not_made_yet_with_their_estimates():
    from experiments.campaign.__main__ import pending_pieces

    pending = pending_pieces()
    text = ri.render([], "abc", pending)
    assert "## Not made yet" in text
    for p in pending:
        assert f"| {p['piece']} | {p['command']} | {p['minutes']:.0f} |" in text
    assert "has run every piece." in ri.render([], "abc", ())
    one = [dict(piece="verdict slice: SAC", command="python -m experiments.verdict --slice added", minutes=18.4)]
    assert "has 1 piece still to run, about 0.3 h" in ri.render([], "abc", one)
    assert "| verdict slice: SAC | python -m experiments.verdict --slice added | 18 |" in ri.render([], "abc", one)

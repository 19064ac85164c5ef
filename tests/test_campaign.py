"""The re-make campaign (experiments/campaign): its plan covers every pending result in the
issue's order, a piece is done only when its manifests are fresh, and a landed piece commits
exactly its results with the pending list and the index doc brought up to date."""

from __future__ import annotations

import json
import os
import subprocess

import pytest

from experiments.campaign import __main__ as campaign
from experiments.campaign.plan import PIECES
from experiments.common import results_index as ri


def test_the_plan_re_makes_every_pending_result_in_the_issues_order():
    steps = [p.step for p in PIECES]
    assert steps == sorted(steps) and set(steps) == set(range(1, 10))
    assert len({p.name for p in PIECES}) == len(PIECES)
    covered = [path for p in PIECES for path in (*p.paths(), *p.retire)]
    orphans = [r for r in ri.pending() if not any(r == c or r.startswith(c.rstrip("/") + "/") for c in covered)]
    assert not orphans, f"pending results that no piece of the campaign re-makes: {orphans}"
    names = [p.name for p in PIECES]
    assert names.index("the calibrated preset takes the reading and the six's rates") < names.index("study tune-added")
    assert names.index("the calibrated preset takes SAC's rate") < names.index("fig2 calibrated")  # tuning first
    assert names[-1] == "verdict of the six and SAC" and dict(PIECES[-1].config_has) == {"with_added": True}


def _manifest(code_flags=" ".join(ri.PORTABLE_XLA_FLAGS), **extra):
    return {"command": "python -m x", "git_commit": "a" * 40, "git_dirty": False, "xla_flags": code_flags,
            "device": {"xla_pool_threads": ri.XLA_POOL_THREADS}, **extra}


def _tree(root, files):
    for path, text in files.items():
        full = os.path.join(root, path)
        os.makedirs(os.path.dirname(full), exist_ok=True)
        with open(full, "w") as f:
            f.write(text if isinstance(text, str) else json.dumps(text))


def test_a_piece_is_done_only_when_each_manifest_is_fresh_and_complete(tmp_path):
    root = str(tmp_path)
    _tree(root, {"envs/a.py": "X = 1\n", "htron_jax/b.py": "Y = 2\n"})
    code = ri.tree_fingerprint(root)
    piece = campaign.PIECES[0].__class__("p", 1, ("m",), ("results/p/manifest.json",),
                                         config_has=(("with_added", True),))
    assert not campaign.is_done(piece, root)  # missing
    cases = {"fresh": (_manifest(training_code=code, config={"with_added": True}), True),
             "other code": (_manifest(training_code="0" * 16, config={"with_added": True}), False),
             "dirty": (_manifest(training_code=code, git_dirty=True, config={"with_added": True}), False),
             "native": (_manifest("", training_code=code, config={"with_added": True}), False),
             "stopped part-way": (_manifest(training_code=code, complete=False, config={"with_added": True}), False),
             "another config": (_manifest(training_code=code, config={"with_added": False}), False)}
    for name, (manifest, done) in cases.items():
        _tree(root, {"results/p/manifest.json": manifest})
        assert campaign.is_done(piece, root) is done, name


def _git(root, *args):
    return subprocess.run(["git", *args], cwd=root, check=True, capture_output=True, text=True).stdout


def test_landing_commits_the_piece_and_takes_it_off_the_pending_list(tmp_path, monkeypatch):
    root = str(tmp_path)
    _tree(root, {"envs/a.py": "X = 1\n", "htron_jax/b.py": "Y = 2\n", "notes.txt": "mine\n"})
    code = ri.tree_fingerprint(root)
    _tree(root, {"results/p/manifest.json": _manifest(training_code="0" * 16),
                 "results/q/manifest.json": _manifest(training_code="0" * 16),
                 "results/p/old/manifest.json": _manifest(training_code="0" * 16),
                 ri.PENDING: "# the list\nresults/p/manifest.json\nresults/p/old/manifest.json\nresults/q/manifest.json\n",
                 ri.INDEX_DOC: "old\n"})
    _git(root, "init", "-q")
    _git(root, "-c", "user.name=t", "-c", "user.email=t@t", "add", "-A")
    _git(root, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "start")
    monkeypatch.setattr(campaign, "ROOT", root)
    monkeypatch.setattr(ri, "ROOT", root)
    monkeypatch.setenv("GIT_AUTHOR_NAME", "t")
    monkeypatch.setenv("GIT_AUTHOR_EMAIL", "t@t")
    monkeypatch.setenv("GIT_COMMITTER_NAME", "t")
    monkeypatch.setenv("GIT_COMMITTER_EMAIL", "t@t")
    # the piece re-made results/p (its old sub-result is no longer made: pruned); q is untouched
    _tree(root, {"results/p/manifest.json": _manifest(training_code=code), "results/p/a.csv": "1\n",
                 "notes.txt": "mine, not committed\n"})
    piece = PIECES[0].__class__("p", 1, ("m",), ("results/p/manifest.json",), prune=("results/p",))
    campaign.land(piece, root, 60.0)
    committed = _git(root, "show", "--name-status", "--format=%s", "HEAD").splitlines()
    assert committed[0].startswith(f"results: p, re-made at training code {code}")
    assert sorted(committed[2:]) == sorted(["A\tresults/p/a.csv", "M\tresults/p/manifest.json",
                                            "D\tresults/p/old/manifest.json", f"M\t{ri.PENDING}",
                                            f"M\t{ri.INDEX_DOC}"])
    with open(os.path.join(root, ri.PENDING)) as f:
        assert f.read() == "# the list\nresults/q/manifest.json\n"
    assert _git(root, "status", "--porcelain").strip() == "M notes.txt"  # the rest of the tree is left alone
    with open(os.path.join(root, ri.INDEX_DOC)) as f:
        assert "1 of 2 results are fresh" in f.read()


def test_status_lists_every_piece_with_the_time_left(capsys):
    campaign.main(["status"])
    out = capsys.readouterr().out.splitlines()
    assert len(out) == len(PIECES) + 1 and out[0].split()[:3] == ["1.", "step", "1"]
    assert "pieces done at training code" in out[-1] and " h on 2 cores" in out[-1]


def test_sync_is_refused_without_another_checkout():
    with pytest.raises(SystemExit):
        campaign.main(["run", "--sync"])


def test_pieces_stay_under_about_45_minutes_and_measured_estimates_are_not_scaled(tmp_path):
    rows, scale, _ = campaign.estimates(str(tmp_path))  # nothing done here: every piece pending
    assert scale == 1.0
    long = [(p.name, round(s / 60)) for _, p, _, s in rows if p.measured_today and s > 48 * 60]  # "about 45"
    assert not long, long
    six = [p for p in PIECES if p.name.startswith("verdict slice: the six")]
    assert len(six) == 4 and all(p.measured_today for p in six)


def test_a_pending_piece_takes_its_own_steps_ratio_once_a_piece_of_that_step_is_done(monkeypatch, tmp_path):
    """Training pieces took 0.5x their estimates, the one done bench 3x its: the benches still pending
    are estimated at 3x, a step with none done at the overall ratio."""
    scaled = [(i, p) for i, p in enumerate(PIECES, 1) if not p.measured_today]
    done = {i for i, p in scaled if p.step in (1, 2)} | {next(i for i, p in scaled if p.step == 7)}
    monkeypatch.setattr(campaign, "is_done", lambda piece, root, code: PIECES.index(piece) + 1 in done)
    monkeypatch.setattr(campaign, "measured_estimate",
                        lambda piece, root, own: piece.estimate_s * (3.0 if piece.step == 7 else 0.5))
    rows, scale, n = campaign.estimates(str(tmp_path), code="x")
    assert n == len(done) >= 5
    bench = next(s / p.estimate_s for i, p, d, s in rows if not d and p.step == 7 and not p.measured_today)
    assert bench == pytest.approx(3.0)
    other = next(s / p.estimate_s for i, p, d, s in rows if not d and p.step == 5)
    assert other == pytest.approx(scale) and 0.5 < scale < 3.0


def test_a_fresh_checkpoints_piece_trains_in_a_folder_of_its_own(monkeypatch, tmp_path):
    from experiments.paper import settings

    assert campaign.CHECKPOINTS_ENV == settings.CHECKPOINTS_ENV
    monkeypatch.delenv(settings.CHECKPOINTS_ENV, raising=False)
    assert settings.checkpoint_dir() == os.path.join(settings.ROOT, "checkpoints")
    monkeypatch.setenv(settings.CHECKPOINTS_ENV, str(tmp_path))
    assert settings.checkpoint_dir() == str(tmp_path)
    assert [p.name for p in PIECES if p.fresh_checkpoints] == ["fig2 calibrated + SAC"]


def test_each_brax_ppo_piece_writes_the_folder_its_manifest_is_looked_for_in():
    """A piece whose command writes elsewhere never lands: its declared manifest stays stale."""
    from experiments.brax_ppo.train import default_out, parse_args

    pieces = [p for p in PIECES if p.argv[0] == "experiments.brax_ppo.train"]
    assert len(pieces) == 2
    for piece in pieces:
        args = parse_args(list(piece.argv[1:]))
        out = args.out or default_out(args.env, args.preset)
        assert [os.path.dirname(m) for m in piece.manifests] == [out], piece.name
    assert default_out("htron_goal", "literal") != default_out("htron_goal", "calibrated")

"""experiments/common/reproduced.py on a temporary git repository: a run that rewrites its files
with the same bytes is reported byte-identical; one that changes them is reported with the
largest CSV difference and where it is, a changed size for other files, and "new" for a file
that was never committed."""

from __future__ import annotations

import json
import subprocess

import pytest

from experiments.common import reproduced

CSV = "method,seed,final_return\nhtron,0,1.5\nhtron,1,2.25\nppo,0,-0.5\n"


def git(repo, *args):
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=repo, check=True,
                   capture_output=True)


@pytest.fixture
def repo(tmp_path):
    folder = tmp_path / "results" / "fig2"
    folder.mkdir(parents=True)
    (folder / "summary.csv").write_text(CSV)
    (folder / "fig2.png").write_bytes(b"\x89PNG\0\1\2")
    (folder / "manifest.json").write_text(json.dumps({"wall_time_s": 300.0, "outputs": ["summary.csv", "fig2.png"]}))
    git(tmp_path, "init", "-q")
    git(tmp_path, "add", ".")
    git(tmp_path, "commit", "-qm", "results")
    return tmp_path, folder


def test_a_rerun_with_the_same_bytes_is_byte_identical(repo):
    root, folder = repo
    (folder / "summary.csv").write_text(CSV)  # rewritten, same bytes
    said = []
    lines = reproduced.report(str(folder), repo=str(root), echo=said.append)
    assert lines == {"results/fig2/summary.csv": reproduced.IDENTICAL, "results/fig2/fig2.png": reproduced.IDENTICAL,
                     "results/fig2/manifest.json": reproduced.IDENTICAL}
    assert said[0].endswith("2 of 2 outputs byte-identical")


def test_a_rerun_that_differs_says_where_and_by_how_much(repo):
    root, folder = repo
    (folder / "summary.csv").write_text(CSV.replace("2.25", "2.5").replace("-0.5", "-0.375"))
    (folder / "fig2.png").write_bytes(b"\x89PNG\0\1\2\3")
    (folder / "table.md").write_text("| a |\n")
    (folder / "manifest.json").write_text(json.dumps({"wall_time_s": 310.0,
                                                      "outputs": ["summary.csv", "fig2.png", "table.md"]}))
    said = []
    lines = reproduced.report(str(folder), repo=str(root), echo=said.append)
    assert lines["results/fig2/summary.csv"] == ("differs: largest absolute difference 0.25 at row 2, column "
                                                 "'final_return' (2.25 committed, 2.5 now)")
    assert lines["results/fig2/fig2.png"] == "differs (7 bytes committed, 8 now)"
    assert lines["results/fig2/table.md"].startswith("new")
    assert lines["results/fig2/manifest.json"].startswith("manifest rewritten")
    assert said[0].endswith("0 of 3 outputs byte-identical") and len(said) == 5


def test_csv_shape_and_text_changes_are_named():
    assert reproduced.csv_difference(b"a,b\n1,2\n", b"a,c\n1,2\n") == (
        "differs: the columns changed; added ['c']; removed ['b']; every shared column identical")
    assert reproduced.csv_difference(b"a,b\n1,2\n", b"a,x,b\n1.5,0,2\n") == (
        "differs: the columns changed; added ['x']; largest absolute difference 0.5 at row 1, column 'a' (1 committed, 1.5 now)")
    assert reproduced.csv_difference(b"a,b\n1,2\n", b"a,b\n1,2\n3,4\n") == "differs: 1 rows committed, 2 now"
    assert reproduced.csv_difference(b"m,x\nppo,1\n", b"m,x\ntrpo,1\n") == (
        "differs: first text difference at row 1, column 'm' ('ppo' committed, 'trpo' now)")
    assert reproduced.csv_difference(b"x\n1.0\n", b"x\n1\n") == "differs: largest absolute difference 0 at row 1, column 'x' (1.0 committed, 1 now)"


def test_only_training_times_differing_is_the_same_numbers_and_a_number_that_moved_is_not(tmp_path):
    """Seconds a program trained are never the same twice: a CSV or .npz whose only differences are
    its training-time columns or entries counts as reproduced; any other moved value does not."""
    import io

    import numpy as np

    old = "method,final_return,joint_program_train_s\nhtron,1.5,51.0\nppo,2.0,51.0\n"
    assert reproduced.csv_difference(old.encode(), old.replace("51.0", "43.2").encode()) == reproduced.SAME_NUMBERS
    moved = old.replace("51.0", "43.2").replace("1.5", "1.25")
    assert reproduced.csv_difference(old.encode(), moved.encode()).startswith("differs: largest absolute difference 0.25")

    def npz(**arrays):
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        return buf.getvalue()

    a = npz(**{"htron/goal/000": np.ones(3, np.float32), "htron/goal/wall_time_s": np.array(51.0)})
    b = npz(**{"htron/goal/000": np.ones(3, np.float32), "htron/goal/wall_time_s": np.array(43.2)})
    c = npz(**{"htron/goal/000": np.full(3, 1.5, np.float32), "htron/goal/wall_time_s": np.array(51.0)})
    assert reproduced.npz_difference(a, b).startswith("the same numbers")
    assert reproduced.npz_difference(a, c) == "differs: 1 arrays, first 'htron/goal/000'"

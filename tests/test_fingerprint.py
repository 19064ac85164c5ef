"""The run key's code digest: prose edits keep a checkpoint, code edits retire it."""

import os

from experiments.common.fingerprint import tree_fingerprint

MODULE = '''"""Module docstring."""

def step(x):
    """Function docstring."""
    return x + 1  # a comment
'''


def _tree(tmp_path, name, source, xml="<mujoco/>"):
    root = tmp_path / name
    for package in ("envs", "htron_jax", os.path.join("htron_jax", "planners")):
        (root / package).mkdir(parents=True)
    (root / "envs" / "robot.py").write_text(source)
    (root / "envs" / "robot.xml").write_text(xml)
    (root / "htron_jax" / "planners" / "dwa.py").write_text(f"X = {len(name)}\n")  # differs per tree
    (root / "htron_jax" / "export.py").write_text(f"Y = {len(name)}\n")  # so does the numpy export
    (root / "envs" / "presets.py").write_text(f"PRESETS = {{'p': {len(name)}}}\n")  # and the presets (run keys name them)
    (root / "htron_jax" / "tuned.json").write_text(f'{{"calibrated": {len(name)}}}\n')  # and the tuned table (data)
    return str(root)


def test_docstrings_comments_planners_the_export_and_the_presets_do_not_change_the_digest(tmp_path):
    base = tree_fingerprint(_tree(tmp_path, "a", MODULE))
    prose = MODULE.replace("Module docstring.", "Another text.").replace("a comment", "other words")
    prose = prose.replace('    """Function docstring."""\n', "\n    # only a comment now\n")
    assert tree_fingerprint(_tree(tmp_path, "bb", prose)) == base


def test_a_statement_or_an_asset_changes_the_digest(tmp_path):
    base = tree_fingerprint(_tree(tmp_path, "a", MODULE))
    assert tree_fingerprint(_tree(tmp_path, "b", MODULE.replace("x + 1", "x + 2"))) != base
    assert tree_fingerprint(_tree(tmp_path, "c", MODULE, xml="<mujoco model='m'/>")) != base
    # a string that is not the first statement is code, not a docstring
    assert tree_fingerprint(_tree(tmp_path, "d", MODULE.replace("return x + 1", "'s'\n    return x + 1"))) != base

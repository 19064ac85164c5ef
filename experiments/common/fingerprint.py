"""What a checkpoint's run key knows of the code: the training code's syntax, not its prose."""

import ast
import hashlib
import os


# Not training code: the numpy export (deployment: never changes a training number), and the env
# presets, whose values every run key and manifest writes out (run_spec, the sweep CLI), so that
# taking the study's choices into a preset keeps the study's own results at today's digest. The
# tuned fields are data (htron_jax/tuned.json), which the digest never reads.
NOT_TRAINING = (os.path.join("htron_jax", "export.py"), os.path.join("envs", "presets.py"))


def tree_fingerprint(root: str) -> str:
    """A digest of the training code under `root` (envs/, htron_jax/ less the planners and the
    numpy export): Python files by their syntax tree less docstrings, so a comment or docstring
    edit keeps checkpoints resumable, while any statement that could change a number starts a
    fresh run."""
    digest = hashlib.sha256()
    for package in ("envs", "htron_jax"):
        for folder, dirs, files in os.walk(os.path.join(root, package)):  # top-down: prune in place
            dirs[:] = sorted(d for d in dirs if d not in ("planners", "__pycache__"))
            for name in sorted(files):
                path = os.path.join(folder, name)
                if os.path.relpath(path, root) in NOT_TRAINING:
                    continue
                if name.endswith(".py"):
                    with open(path, encoding="utf-8") as f:
                        content = _code_without_docstrings(f.read()).encode()
                elif name.endswith(".xml"):
                    with open(path, "rb") as f:
                        content = f.read()
                else:
                    continue
                digest.update(os.path.relpath(path, root).encode() + content)
    return digest.hexdigest()[:16]


def _code_without_docstrings(source: str) -> str:
    tree = ast.parse(source)
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(body, list) and body and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree)

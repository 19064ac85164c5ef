"""README.md and docs/: the generated tables match the results files, and every reference resolves.

Fast: JAX is imported only for the method registry's labels (experiments/docs/blocks.py), and
in one subprocess that runs `--help` of every `python -m` module the docs name (together).
"""

import glob
import os
import re
import subprocess
import sys

import pytest

from experiments.docs import blocks, render

ROOT = render.ROOT
DOCS = [os.path.relpath(p, ROOT) for p in render.doc_paths()]
# Folders that runs create (git-ignored): a doc may name them though a clean clone lacks them.
RUN_OUTPUTS = ("results/quick/", "results/checkpoints/", "results/sweeps/", ".venv/")


def read(rel):
    with open(os.path.join(ROOT, rel)) as f:
        return f.read()


def code_spans(text):
    """Inline code spans and the lines of fenced code blocks."""
    fenced = re.findall(r"^```[^\n]*\n(.*?)^```", text, re.M | re.S)
    inline = re.findall(r"`([^`\n]+)`", re.sub(r"^```[^\n]*\n.*?^```", "", text, flags=re.M | re.S))
    lines = [re.sub(r"(^|\s)#.*", "", line) for block in fenced for line in block.splitlines()]  # no comments
    return inline + lines


def slug(heading):
    """GitHub's anchor of a Markdown heading."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(rel):
    seen, out = {}, set()
    for heading in re.findall(r"^#+ (.+)$", read(rel), re.M):
        s = slug(heading)
        out.add(s if s not in seen else f"{s}-{seen[s]}")
        seen[s] = seen.get(s, 0) + 1
    return out


def test_generated_tables_are_up_to_date():
    stale = []
    for rel in DOCS:
        stale += [f"{rel}: {name}" for name in render.regenerate(read(rel), blocks.BLOCKS, blocks.labels(), rel)[1]]
    assert not stale, f"run `make docs`; out of date: {stale}"


def test_check_names_an_edited_block():
    text = read("README.md")
    match = render.BLOCK_RE.search(text)
    assert match, "README.md has no generated block"
    body = match.group("body")
    edited = text.replace(body, body.replace("|", "| 1", 3), 1)
    assert render.regenerate(edited, blocks.BLOCKS, blocks.labels())[1] == [match.group("name")]
    with pytest.raises(KeyError, match="no-such-block"):
        render.regenerate("<!-- BEGIN GENERATED: no-such-block -->\n<!-- END GENERATED: no-such-block -->",
                          blocks.BLOCKS, blocks.labels())


def test_check_command_exits_zero():
    out = subprocess.run([sys.executable, "-m", "experiments.docs", "--check"], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_every_block_is_used():
    used = {m.group("name") for rel in DOCS for m in render.BLOCK_RE.finditer(read(rel))}
    assert set(blocks.BLOCKS) <= used, f"blocks no doc shows: {sorted(set(blocks.BLOCKS) - used)}"


def test_missing_field_is_an_error_naming_it():
    table = render.Table("results/fig2/summary.csv", columns=(("x", "{no_such_column}"),))
    with pytest.raises(KeyError, match="no_such_column"):
        render.render_table("t", table, blocks.labels())


def test_lookup_and_formats():
    row = {"a": {"0.001": 0.125, "b.c": [1.5, None]}, "m": "ppo_cauchy", "x": "nan"}
    assert render.lookup(row, "a.0.001") == 0.125 and render.lookup(row, "a.b.c.0") == 1.5
    fmt = render._Formatter(blocks.labels())
    assert fmt.format("{a.0.001:.1P} % {m!l} {x:.2f}", **row) == "12.5 % PPO (Cauchy) –"
    with pytest.raises(KeyError, match="a.nope"):
        render.lookup(row, "a.nope")


def test_relative_links_and_anchors_exist():
    bad = []
    for rel in DOCS:
        for target in re.findall(r"\]\(([^)\s]+)\)", read(rel)):
            if re.match(r"[a-z]+:", target):
                continue
            path, _, anchor = target.partition("#")
            full = os.path.normpath(os.path.join(os.path.dirname(rel), path)) if path else rel
            if not os.path.exists(os.path.join(ROOT, full)):
                bad.append(f"{rel}: {target}")
            elif anchor and full.endswith(".md") and anchor not in anchors(full):
                bad.append(f"{rel}: {target} (no such heading)")
    assert not bad, bad


def repo_paths(text):
    for span in code_spans(text):
        for token in span.split():
            token = token.strip("'\",;:()")
            # A path has a '/' (a bare file name is relative to a folder named nearby) and starts at a
            # top-level folder, or ends like a file or folder (so `reward/heading`, a metric, is not one).
            if re.fullmatch(r"[\w.*-]+(/[\w.*-]*)+", token) and not token.startswith(("http", "-")) and (
                    os.path.isdir(os.path.join(ROOT, token.split("/")[0])) or re.search(r"(\.\w+|/)$", token)):
                yield token


def test_backticked_repository_paths_exist():
    bad = []
    for rel in DOCS:
        for path in repo_paths(read(rel)):
            if path.startswith(RUN_OUTPUTS) or "<" in path:
                continue
            if not glob.glob(os.path.join(ROOT, path)):
                bad.append(f"{rel}: {path}")
    assert not bad, bad


def test_make_targets_exist():
    targets = set(re.findall(r"^([\w-]+):", read("Makefile"), re.M))
    named = {(rel, t) for rel in DOCS for span in code_spans(read(rel))
             for t in re.findall(r"(?:^|[\s;(])make (?:-o \S+ )?([a-z][\w*-]*)", span)}
    assert named, "no make target found in the docs"
    missing = sorted(f"{rel}: make {t}" for rel, t in named
                     if t not in targets and not (t.endswith("*") and any(x.startswith(t[:-1]) for x in targets)))
    assert not missing, missing


HELP_ALL = """
import runpy, sys
bad = []
for module in sys.argv[1:]:
    sys.argv = [module, "--help"]
    try:
        runpy.run_module(module, run_name="__main__", alter_sys=True)
        bad.append(f"{module}: --help did not exit")
    except SystemExit as e:
        if e.code not in (0, None):
            bad.append(f"{module}: exit {e.code}")
    except Exception as e:
        bad.append(f"{module}: {type(e).__name__}: {e}")
print("BAD", bad)
sys.exit(1 if bad else 0)
"""


def test_python_modules_run_help():
    modules = sorted({m for rel in DOCS for span in code_spans(read(rel))
                      for m in re.findall(r"python -m ([\w.]+)", span)})
    assert modules, "no `python -m` module found in the docs"
    out = subprocess.run([sys.executable, "-c", HELP_ALL, *modules], cwd=ROOT, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]


def test_each_page_opens_with_a_three_line_summary():
    bad = []
    for rel in DOCS:
        if rel == "README.md":
            continue
        lines = read(rel).splitlines()
        head = lines[:6]
        if not (head[0].startswith("# ") and head[1] == "" and all(l and not l.startswith(("#", "|", "- ", "```", "!"))
                                                                 for l in head[2:5]) and head[5] == ""):
            bad.append(rel)
    assert not bad, f"pages without a title and a three-line summary: {bad}"


def test_the_prose_names_the_reading_the_study_selected():
    """docs/study.md names the chosen reading in prose; it must be selection.json's."""
    import json

    with open(os.path.join(ROOT, "results", "study", "selection.json")) as f:
        chosen = json.load(f)["reading"]
    text = read("docs/study.md")
    named = re.findall(r'"([^"]+)" is the first reading in protocol order to pass R4 and R3', text)
    assert named == [chosen], (named, chosen)
    assert f'the learning reading "{chosen}": first to pass R4 and R3' in text

"""experiments/ is layered: common < sweeps < the packages that make outputs (paper, brax_ppo,
control) < bench, study, mechanism and ablation (bench reruns the paper's pipeline, e.g. on either engine;
the others reuse the paper's labels, specs and evaluation; none imports another) < verdict
(the study's readings at 20 seeds) < campaign (the re-make, piece by piece) < docs (tables from
everyone's results, and the pieces the campaign has still to run). Every
import between its modules, lazy ones inside functions included, goes down a layer or stays in
its package, and no import chain comes back to where it started. Read from the source with
`ast`; nothing is imported."""

import ast
import os

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LAYERS = {"common": 0, "sweeps": 1, "paper": 2, "brax_ppo": 2, "control": 2, "bench": 3, "mechanism": 3, "ablation": 3, "study": 3, "verdict": 4, "sigma_test": 4, "campaign": 5, "docs": 6}


def modules(root=os.path.join(REPO, "experiments")):
    """{dotted module name: path} of every .py under experiments/ (packages by their __init__)."""
    out = {}
    for folder, dirs, files in os.walk(root):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in files:
            if name.endswith(".py"):
                rel = os.path.relpath(os.path.join(folder, name), REPO)[:-3].split(os.sep)
                out[".".join(rel[:-1] if rel[-1] == "__init__" else rel)] = os.path.join(folder, name)
    return out


def imports_of(source: str, known) -> set:
    """The experiments modules `source` imports anywhere in it; `from pkg import mod` names mod."""
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("experiments"))
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("experiments"):
            subs = {f"{node.module}.{a.name}" for a in node.names} & set(known)
            found.update(subs or {node.module})
            if len(subs) < len(node.names):
                found.add(node.module)
    return {m for m in found if m != "experiments"}


def graph():
    mods = modules()
    return {m: imports_of(open(path).read(), mods) for m, path in mods.items()}


def layer(module: str):
    """The layer of a module: its subpackage's, None for experiments/ itself and top-level files."""
    parts = module.split(".")
    return LAYERS.get(parts[1], "unknown") if len(parts) > 2 or (len(parts) == 2 and parts[1] in LAYERS) else None


def upward_imports(g) -> list:
    bad = []
    for m, deps in g.items():
        for d in deps:
            lm, ld = layer(m), layer(d)
            if "unknown" in (lm, ld):
                bad.append(f"{m} -> {d}: subpackage not in LAYERS; give it a layer")
            elif ld is None and lm is not None:
                bad.append(f"{m} -> {d}: a subpackage imports a top-level experiments module")
            elif lm is not None and m.split(".")[1] != d.split(".")[1] and ld >= lm:
                bad.append(f"{m} (layer {lm}) -> {d} (layer {ld}): not a lower layer")
    return sorted(bad)


def cycles(g) -> list:
    """Every import cycle, as a list of modules, found by depth-first search."""
    found, state = [], {}

    def visit(m, path):
        state[m] = "open"
        for d in sorted(g.get(m, ())):
            if state.get(d) == "open":
                found.append(path[path.index(d):] + [d])
            elif d not in state:
                visit(d, path + [d])
        state[m] = "done"

    for m in sorted(g):
        if m not in state:
            visit(m, [m])
    return found


def test_no_upward_import_and_no_cycle():
    g = graph()
    assert "experiments.sweeps.runner" in g and "experiments.common.provenance" in g["experiments.sweeps.runner"]
    assert upward_imports(g) == []
    assert cycles(g) == []


def test_common_imports_nothing_else_from_experiments():
    g = graph()
    assert all(d.startswith("experiments.common") for m, deps in g.items() if layer(m) == 0 for d in deps)


@pytest.mark.parametrize("g, expect", [
    ({"experiments.sweeps.runner": {"experiments.paper.settings"}}, "not a lower layer"),
    ({"experiments.paper.fig1": {"experiments.bench.env"}}, "not a lower layer"),
    ({"experiments.newpkg.x": {"experiments.common.stats"}}, "not in LAYERS"),
    ({"experiments.study.cli": {"experiments.scratch"}}, "top-level"),
])
def test_checker_flags_upward_imports(g, expect):
    bad = upward_imports(g)
    assert len(bad) == 1 and expect in bad[0]


def test_checker_finds_cycles_and_reads_lazy_imports():
    src = "def f():\n    from experiments.sweeps import cli, many\n    from experiments.common.stats import smooth\n"
    known = {"experiments.sweeps.cli", "experiments.sweeps.many", "experiments.common.stats"}
    assert imports_of(src, known) == known
    g = {"a.x": {"a.y"}, "a.y": {"a.z"}, "a.z": {"a.x"}, "a.w": set()}
    assert cycles(g) == [["a.x", "a.y", "a.z", "a.x"]]
    assert cycles({"a.x": {"a.y"}, "a.y": set()}) == []

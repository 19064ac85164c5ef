"""Atomic result files and the manifest every results folder carries: the one place for
git state, package versions, the device and the command line.

A crash (SIGKILL included) never leaves a half-written file: everything is written to a
temporary file in the same folder and moved into place with `os.replace` (atomic on POSIX).
A manifest holds no machine paths (repo-relative or nothing), so it reads the same on any
checkout and can be committed. A command that writes under results/ refuses to start on a
tree with uncommitted code unless given --allow-dirty (refuse_dirty_tree), so every committed
number comes from a commit.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from importlib import metadata
from typing import Optional

from experiments.common.fingerprint import tree_fingerprint
from experiments.common.portable_compile import pool_threads

PACKAGES = ("jax", "jaxlib", "brax", "mujoco", "mujoco-mjx", "flax", "optax", "numpy", "scipy", "matplotlib")
REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CODE_DIRS = ("envs", "htron_jax", "experiments")
CODE_PATHS = (*CODE_DIRS, "pyproject.toml")  # what "dirty" looks at: the code and its pinned dependencies
# Under results/ but gitignored, never committed: smoke tests (--quick) and scratch, which may come
# from uncommitted code (a smoke test of the very edits); every other folder of results/ may not.
SCRATCH_RESULTS = ("results/quick", "results/_scratch")
OUTSIDE = "<outside repo>"


@contextlib.contextmanager
def atomic_open(path: str, mode: str = "w"):
    """Open a temp file beside `path`; on success it replaces `path`, on error it is removed."""
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix="." + os.path.basename(path) + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; results are for everyone to read
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.remove(tmp)
        raise


def atomic_write_bytes(path: str, data: bytes):
    with atomic_open(path, "wb") as f:
        f.write(data)


def atomic_write_text(path: str, text: str):
    with atomic_open(path, "w") as f:
        f.write(text)


def atomic_write_json(path: str, obj):
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True, default=str) + "\n")


def atomic_write_csv(path: str, rows):
    """Rows (dicts with the same keys) as CSV, header from the first row's keys."""
    if not rows:
        raise ValueError(f"atomic_write_csv: no rows to write to {path!r}")
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(path, buf.getvalue())


def atomic_savefig(fig, path: str, **kwargs):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", **kwargs)
    atomic_write_bytes(path, buf.getvalue())


def _git(*args):
    return subprocess.run(["git", *args], cwd=REPO_ROOT, capture_output=True, text=True, timeout=30)


def _head_and_dirty_files():
    """(commit, sorted repo-relative paths of uncommitted code), (None, None) without git. Uncommitted
    code: tracked files under CODE_PATHS that differ from HEAD, or untracked (not ignored) .py files
    under CODE_DIRS: code a result may come from."""
    try:
        head = _git("rev-parse", "HEAD")
        if head.returncode != 0:
            return None, None
        changed = _git("diff", "--name-only", "--relative", "-z", "HEAD", "--", *CODE_PATHS)
        untracked = _git("ls-files", "-z", "--others", "--exclude-standard", "--", *(f"{d}/*.py" for d in CODE_DIRS))
    except (OSError, subprocess.SubprocessError):
        return None, None
    failed = [f"<git failed: {r.stderr.strip()}>" for r in (changed, untracked) if r.returncode != 0]
    files = {f for r in (changed, untracked) for f in r.stdout.split("\0") if f}
    return head.stdout.strip(), failed + sorted(files)  # a failed git call counts as dirty: never a false "clean"


def git_state():
    """(commit, dirty), (None, None) without git; dirty: see _head_and_dirty_files."""
    commit, files = _head_and_dirty_files()
    return (None, None) if commit is None else (commit, bool(files))


def dirty_files():
    """The uncommitted code files (repo-relative, sorted), [] on a clean tree, None without git."""
    return _head_and_dirty_files()[1]


def git_commit(state=None) -> str:
    """The commit, with "-dirty" appended when git_state() says so; "unknown" without git."""
    commit, dirty = git_state() if state is None else state
    return "unknown" if commit is None else commit + ("-dirty" if dirty else "")


def package_versions():
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


SIMD_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512_bf16", "amx_tile", "asimd", "sve")


def cpu_model_and_isa(cpuinfo: str = "/proc/cpuinfo") -> dict:
    """The CPU's model and vector extensions: XLA compiles for the host's instruction set, so the
    same seed can give different last bits (and, through training, different runs) on another CPU."""
    try:
        with open(cpuinfo) as f:
            text = f.read()
    except OSError:
        return {}
    fields = dict(line.split(":", 1) for line in text.splitlines() if ":" in line)
    fields = {k.strip(): v.strip() for k, v in fields.items()}
    flags = set((fields.get("flags") or fields.get("Features") or "").split())
    return {"cpu_model": fields.get("model name", fields.get("CPU part", "unknown")),
            "cpu_simd": [f for f in SIMD_FLAGS if f in flags]}


def device_description(with_jax: bool = True):
    """The machine; `with_jax=False` leaves jax uninitialised (a parent that must not grab a GPU)."""
    out = {
        "cpu_count": os.cpu_count(),
        "machine": platform.machine(),
        "processor": platform.processor() or platform.machine(),
        **cpu_model_and_isa(),
        "python": sys.version.split()[0],
        "xla_pool_threads": pool_threads(),  # None: XLA's own choice, the CPU count (numbers then follow it)
    }
    if with_jax:
        import jax

        devices = jax.devices()
        out.update(platform=devices[0].platform, devices=[str(d) for d in devices])
    return out


def portable(value):
    """`value` with machine paths removed: the repo's absolute path becomes repo-relative
    anywhere in a string, and any other absolute path becomes `<outside repo>/<name>`."""
    if isinstance(value, dict):
        return {k: portable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [portable(v) for v in value]
    if not isinstance(value, str):
        return value
    for root in sorted({REPO_ROOT, os.path.realpath(REPO_ROOT)}, key=len, reverse=True):
        if value == root:
            return "."
        value = value.replace(root + os.sep, "")
    if os.path.isabs(value):
        return f"{OUTSIDE}/{os.path.basename(value.rstrip(os.sep))}"
    return value


def command_line(argv=None, main_module=None) -> str:
    """How the run was started, as a reader would retype it from the repo root:
    `python -m experiments.paper fig2 --quick` (no interpreter path)."""
    if argv is None:
        argv = sys.argv
        spec = getattr(sys.modules.get("__main__"), "__spec__", None)
        main_module = main_module or getattr(spec, "name", None)
    if main_module:
        head = ["python", "-m", main_module.removesuffix(".__main__")]
    else:
        head = ["python", os.path.relpath(argv[0], REPO_ROOT) if argv and _inside_repo(argv[0]) else
                os.path.basename(argv[0]) if argv else ""]
    return " ".join(portable([*head, *argv[1:]]))


def _inside_repo(path):
    real = os.path.realpath(path)
    return real == os.path.realpath(REPO_ROOT) or real.startswith(os.path.realpath(REPO_ROOT) + os.sep)


@dataclasses.dataclass(frozen=True)
class RunStart:
    """What a process started from: the git state (commit, dirty) and the training code's digest
    (as checkpoint keys use it) when it started, and whether it was given --allow-dirty. The
    commit a manifest records must be the one checked out when the process started: a commit made
    while a long run is going must not be recorded as the commit that made its numbers."""

    git: tuple  # git_state(): (commit, dirty), (None, None) without git
    code: str  # tree_fingerprint(REPO_ROOT)
    allow_dirty: bool = False  # every manifest then says `allow_dirty: true`, so an index of results can flag them

    @classmethod
    def now(cls, allow_dirty: bool = False) -> "RunStart":
        return cls(git_state(), tree_fingerprint(REPO_ROOT), bool(allow_dirty))


# The one process-wide start record (process_start). Not computed at import: every entry point's
# main() calls refuse_dirty_tree right after parsing its arguments, before any work
# (tests/test_dirty_tree.py checks it), and that call records it; a process that never calls it
# (a test, a notebook) records it at its first manifest. A record made explicitly
# (RunStart.now()) can be passed to manifest(start=...) instead.
_START: Optional[RunStart] = None


def process_start(allow_dirty: Optional[bool] = None) -> RunStart:
    """This process's RunStart, made on the first call; `allow_dirty` (when not None) replaces its
    flag (each entry point's own --allow-dirty), the git state and code stay the first call's."""
    global _START
    if _START is None:
        _START = RunStart.now(bool(allow_dirty))
    elif allow_dirty is not None and _START.allow_dirty != bool(allow_dirty):
        _START = dataclasses.replace(_START, allow_dirty=bool(allow_dirty))
    return _START


def add_allow_dirty_argument(parser):
    """--allow-dirty on an entry point's parser (returned, to chain); refuse_dirty_tree reads it."""
    parser.add_argument("--allow-dirty", action="store_true",
                        help="write under results/ even with uncommitted code (the manifest records allow_dirty: true)")
    return parser


def writes_results(path: str) -> bool:
    """Whether `path` (as the process will open it, relative to the cwd) lies in this repo's results/,
    outside SCRATCH_RESULTS: a file that may be committed as a result."""
    real = os.path.realpath(path)

    def inside(rel):
        root = os.path.realpath(os.path.join(REPO_ROOT, rel))
        return real == root or real.startswith(root + os.sep)

    return inside("results") and not any(inside(d) for d in SCRATCH_RESULTS)


def refuse_dirty_tree(allow_dirty: bool, *outputs: str):
    """Exit with status 2 (a message, no traceback) before any work when one of `outputs` lies under
    results/ (writes_results) and the tree has uncommitted code: a committed number must come from a
    commit. --allow-dirty overrides it and is recorded in every manifest. Output elsewhere (a test's
    tmp folder, results/quick/) is never refused. Call it after validating the arguments (a bad value
    keeps its own message), before any work: it records the process's start (process_start), which it
    returns."""
    start = process_start(allow_dirty)
    where = [portable(o) for o in outputs if writes_results(o)]
    files = dirty_files() if where and not allow_dirty else None
    if not files:
        return start
    listing = "".join(f"\n  {f}" for f in files[:40])
    listing += f"\n  ... and {len(files) - 40} more" if len(files) > 40 else ""
    print(f"refusing to write {', '.join(where)}: uncommitted code in the tree (a result must "
          f"come from a commit):{listing}\nCommit (or stash) them, or pass --allow-dirty (make: ALLOW_DIRTY=1) to "
          "write anyway; the manifest then records allow_dirty: true.", file=sys.stderr)
    raise SystemExit(2)


def manifest(config: dict, seeds, wall_time_s: float, device=None, engine=(), start: Optional[RunStart] = None,
             **extra):
    """What a reader needs to trace a number back to the command that made it. The commit is
    the one checked out when the process started (`start`, default process_start()); if HEAD moved
    while it ran, the manifest says so in `git_commit_at_write`. `engine`: the records of how its
    training programs ran (experiments.sweeps.cluster.run_programs' engine_fn), when it trained any."""
    start = process_start() if start is None else start
    state, now = start.git, git_state()
    if now != state:
        extra = {"git_commit_at_write": git_commit(now), **extra}
    cwd = os.getcwd()
    return portable({
        "command": command_line(),
        "cwd": os.path.relpath(cwd, REPO_ROOT) if _inside_repo(cwd) else OUTSIDE,
        "git_commit": git_commit(state),
        "git_dirty": state[1],
        "training_code": start.code,
        **({"allow_dirty": True} if start.allow_dirty else {}),  # started with --allow-dirty
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "config": config,
        "seeds": list(seeds),
        "packages": package_versions(),
        "device": device_description() if device is None else device,
        "wall_time_s": round(wall_time_s, 2),
        # XLA's flags can change what a program computes (README, Tests): recorded when set
        **({"xla_flags": os.environ["XLA_FLAGS"]} if os.environ.get("XLA_FLAGS") else {}),
        **({"engine": list(engine)} if engine else {}),
        **extra,
    })

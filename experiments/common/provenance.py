"""Atomic result files and the manifest every results folder carries: the one place for
git state, package versions, the device and the command line.

A crash (SIGKILL included) never leaves a half-written file: everything is written to a
temporary file in the same folder and moved into place with `os.replace` (atomic on POSIX).
A manifest holds no machine paths (repo-relative or nothing), so it reads the same on any
checkout and can be committed.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from importlib import metadata

PACKAGES = ("jax", "jaxlib", "brax", "mujoco", "mujoco-mjx", "flax", "optax", "numpy", "scipy", "matplotlib")
REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CODE_DIRS = ("envs", "htron_jax", "experiments")  # what "dirty" looks at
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


def git_state():
    """(commit, dirty), (None, None) without git. Dirty: uncommitted changes to tracked files
    under CODE_DIRS, or untracked (not ignored) .py files there: code a result may come from."""
    try:
        head = _git("rev-parse", "HEAD")
        if head.returncode != 0:
            return None, None
        changed = _git("diff", "--quiet", "HEAD", "--", *CODE_DIRS).returncode != 0
        untracked = _git("ls-files", "--others", "--exclude-standard", "--", *(f"{d}/*.py" for d in CODE_DIRS))
        return head.stdout.strip(), changed or bool(untracked.stdout.strip())
    except (OSError, subprocess.SubprocessError):
        return None, None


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


# The code a process runs is the code on disk when it started: a commit made while a long run
# is going must not be recorded as the commit that made its numbers.
STARTED_AT = git_state()


# How this process's training programs ran, one record per batch of programs (the engine, its
# resources, each task's worker): experiments/sweeps/cluster.py appends, every manifest carries them.
ENGINE_RUNS: list = []


def manifest(config: dict, seeds, wall_time_s: float, device=None, **extra):
    """What a reader needs to trace a number back to the command that made it. The commit is
    the one checked out when this process started (see STARTED_AT); if HEAD moved while it ran,
    the manifest says so in `git_commit_at_write`."""
    state, now = STARTED_AT, git_state()
    if now != state:
        extra = {"git_commit_at_write": git_commit(now), **extra}
    cwd = os.getcwd()
    return portable({
        "command": command_line(),
        "cwd": os.path.relpath(cwd, REPO_ROOT) if _inside_repo(cwd) else OUTSIDE,
        "git_commit": git_commit(state),
        "git_dirty": state[1],
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "config": config,
        "seeds": list(seeds),
        "packages": package_versions(),
        "device": device_description() if device is None else device,
        "wall_time_s": round(wall_time_s, 2),
        # XLA's flags can change what a program computes (README, Tests): recorded when set
        **({"xla_flags": os.environ["XLA_FLAGS"]} if os.environ.get("XLA_FLAGS") else {}),
        **({"engine": list(ENGINE_RUNS)} if ENGINE_RUNS else {}),
        **extra,
    })

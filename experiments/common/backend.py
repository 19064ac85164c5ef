"""Which physics engine a training or evaluation target runs on: `--backend {c,mjx}` (make
`BACKEND=`). One place, so every entry point means the same thing by it.

"c" (MuJoCo's C engine) is the default: every committed result was made with it, and a spec
on it keeps the key and checkpoint it always had. "mjx" runs the same envs on MJX, the path
to a GPU. Results of another backend never overwrite the C results: they go under
results/<backend>/ (results/quick/<backend>/ with --quick), which the reproduction check
reports as new files.
"""

from __future__ import annotations

import os

BACKENDS = ("c", "mjx")
DEFAULT_BACKEND = "c"


def check_backend(backend: str) -> str:
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; available: {list(BACKENDS)}")
    return backend


def add_backend_argument(parser, default=DEFAULT_BACKEND):
    """--backend on a training or evaluation CLI (`default` None: only an explicit value counts)."""
    parser.add_argument("--backend", default=default, choices=BACKENDS,
                        help=f"physics engine (default {DEFAULT_BACKEND}: MuJoCo C, which made every committed "
                             "result; mjx: MJX, the GPU path); results of mjx go under results/mjx/")
    return parser


def with_backend(env_overrides: tuple, backend: str) -> tuple:
    """A spec's env_overrides on `backend`: its ("backend", ...) pair replaced in place, so the
    default backend leaves the tuple (and the spec's key) exactly as it was."""
    check_backend(backend)
    if not any(k == "backend" for k, _ in env_overrides):
        raise ValueError(f"with_backend: env_overrides name no backend: {env_overrides!r}")
    return tuple((k, backend if k == "backend" else v) for k, v in env_overrides)


def backend_folder(folder: str, backend: str) -> str:
    """Where a target on `backend` writes: `folder` itself for the default backend; otherwise
    results/[quick/]<backend>/<rest of folder> (a folder outside results/ gets <backend>/ appended)."""
    if check_backend(backend) == DEFAULT_BACKEND:
        return folder
    parts = os.path.normpath(folder).split(os.sep)
    if parts[0] != "results":
        return os.path.join(folder, backend)
    head = 2 if len(parts) > 1 and parts[1] == "quick" else 1
    return os.path.join(*parts[:head], backend, *parts[head:])


def on_backend(spec, backend: str):
    """A RunSpec (experiments/sweeps/runner.py) on `backend`: the same spec for the default one."""
    import dataclasses

    return dataclasses.replace(spec, env_overrides=with_backend(spec.env_overrides, backend))


def backend_argv(backend: str) -> list:
    """The sweep CLI's arguments for `backend`: none for the default, so the commands (and the
    manifests that record them) of a C run stay as they were."""
    return [] if check_backend(backend) == DEFAULT_BACKEND else ["--backend", backend]

"""Run measurements in worker subprocesses, killing a worker that hangs and going on (the workers
of `make bench-env`).

A hung XLA computation cannot be interrupted from inside its process, so each group of
measurements runs in a child (its own process group) that reports over stdout, one
`MARK + json` line per event; the parent enforces a timeout per measurement, SIGKILLs the
child's group on a hang or a crash, records "timeout" / "error" and starts a fresh child for
what is left. A global budget marks the measurements not started in time "skipped".

    child:  serve(specs, run_one)        # run_one(spec) -> result dict
    parent: run_specs(specs, cmd, ...)   # cmd(pending_specs) -> argv of a child
"""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import threading
import time

MARK = "@@BENCH "
REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


# ---- child side --------------------------------------------------------------------------
def emit(obj):
    import sys

    sys.stdout.write(MARK + json.dumps(obj) + "\n")
    sys.stdout.flush()


def serve(specs, run_one, hello=None):
    """Run every spec in order, one 'start' and one 'result' event each; an exception in one
    is recorded as its result and the next one runs."""
    emit({"event": "hello", **(hello or {})})
    for spec in specs:
        emit({"event": "start", "id": spec["id"], "loadavg": list(os.getloadavg())})
        t0 = time.perf_counter()
        try:
            res = dict(run_one(spec), status="ok")
        except Exception as e:
            import traceback

            res = {"status": "error", "error": f"{type(e).__name__}: {e}", "traceback": traceback.format_exc()[-3000:]}
        res["measurement_wall_s"] = time.perf_counter() - t0
        res["loadavg_end"] = list(os.getloadavg())
        emit({"event": "result", "id": spec["id"], "result": res})


# ---- parent side -------------------------------------------------------------------------
def _reader(stream, q, tag):
    for line in iter(stream.readline, ""):
        q.put((tag, line))
    q.put((tag, None))


def _kill(proc):
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # the worker we started, in its own session
        except ProcessLookupError:
            pass
    proc.wait()


def _child_env():
    env = dict(os.environ)
    env["PYTHONPATH"] = REPO_ROOT + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.setdefault("PYTHONHASHSEED", "0")
    return env


def _watch(proc, pending, timeout_s, budget_end, log, results, on_result, describe, info):
    """Follow one child until it ends, hangs or the budget is spent; returns (failure, current id,
    its start time, stderr tail) and the specs still pending."""
    by_id = {s["id"]: s for s in pending}
    q = queue.Queue()
    stderr_tail, load_start = [], {}
    threading.Thread(target=_reader, args=(proc.stdout, q, "out"), daemon=True).start()
    threading.Thread(target=_reader, args=(proc.stderr, q, "err"), daemon=True).start()
    current, t_current = pending[0]["id"], time.perf_counter()
    deadline = t_current + timeout_s  # the first one includes the worker's start-up
    open_streams = 2
    while open_streams:
        left = deadline - time.perf_counter()
        if left <= 0:
            return ("timeout", current, t_current, stderr_tail), pending
        try:
            tag, line = q.get(timeout=min(left, 5.0))
        except queue.Empty:
            continue
        if line is None:
            open_streams -= 1
        elif tag == "err":
            stderr_tail = (stderr_tail + [line.rstrip()])[-40:]
        elif line.startswith(MARK):
            msg = json.loads(line[len(MARK):])
            if msg["event"] == "hello":
                info.update({k: v for k, v in msg.items() if k != "event"})
            elif msg["event"] == "start":
                current, t_current = msg["id"], time.perf_counter()
                deadline = t_current + timeout_s
                load_start[current] = msg["loadavg"]
                log(f"  {current:<24s} running ...")
            elif msg["event"] == "result":
                res = dict(msg["result"], loadavg_start=load_start.get(msg["id"]))
                results[msg["id"]] = res
                pending = [s for s in pending if s["id"] != msg["id"]]
                log(f"  {msg['id']:<24s} {describe(by_id[msg['id']], res)}")
                on_result()
                if pending and time.perf_counter() > budget_end:
                    return ("budget", None, None, stderr_tail), pending
                deadline = time.perf_counter() + timeout_s
    return (None if not pending else "exited", current, t_current, stderr_tail), pending


def run_specs(specs, cmd, timeout_s, budget_end, log, results, on_result, describe, info=None):
    """Run `specs` in children started as `cmd(pending)` (argv) from the repo root; a fresh child
    after a timeout or a crash. Results go into `results` by spec id, `on_result()` after each;
    `budget_end` (a time.perf_counter() value) marks what has not started by then "skipped";
    the children's hello fields go into `info`."""
    pending = list(specs)
    info = {} if info is None else info
    while pending:
        if time.perf_counter() > budget_end:
            for s in pending:
                results[s["id"]] = {"status": "skipped", "reason": "bench budget spent"}
                log(f"  {s['id']:<24s} SKIPPED (budget)")
            on_result()
            return
        proc = subprocess.Popen(cmd(pending), cwd=REPO_ROOT, env=_child_env(), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, bufsize=1, start_new_session=True)
        try:
            (failed, current, t_current, stderr_tail), pending = _watch(
                proc, pending, timeout_s, budget_end, log, results, on_result, describe, info)
        finally:
            _kill(proc)
        if failed in (None, "budget"):
            continue  # the loop top marks the rest skipped, or we are done
        # the current measurement hung, or the worker died before its result: record it, go on
        ids = [s["id"] for s in pending]
        bad = current if current in ids else ids[0]
        if failed == "timeout":
            results[bad] = {"status": "timeout", "timeout_s": timeout_s,
                            "elapsed_s": time.perf_counter() - t_current, "stderr_tail": stderr_tail[-15:]}
        else:
            results[bad] = {"status": "error", "error": f"worker exited with code {proc.returncode}",
                            "stderr_tail": stderr_tail[-15:]}
        log(f"  {bad:<24s} {results[bad]['status'].upper()}")
        on_result()
        pending = [s for s in pending if s["id"] != bad]

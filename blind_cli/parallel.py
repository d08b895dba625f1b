"""Local worker processes: the one process pool behind every parallel loop (benchmark episodes,
demonstrations). Results come back as each task finishes; Ctrl-C reaches the parent alone, which
stops the workers; a worker that dies (killed, out of memory, a crash in native code) is a
:class:`WorkerDied` error, never a hang.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Callable, Iterator, Sequence

from blind_cli.errors import BlindError

# Single-threaded BLAS in workers: J workers share the cores, and a BLAS reduction's rounding
# must not depend on how many threads happened to run it.
SINGLE_THREADED = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

RECYCLES = sys.version_info >= (3, 11)  # ProcessPoolExecutor(max_tasks_per_child=...)


class WorkerDied(BlindError):
    """A worker process vanished (killed, out of memory, or crashed in native code)."""


def _init_worker() -> None:
    # Ctrl-C reaches the whole process group: the parent alone handles it (and stops the workers).
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def environment(env: dict[str, str] | None):
    """Environment variables the worker processes are started with (unset ones only)."""
    env = env or {}
    saved = {k: os.environ.get(k) for k in env}
    for k, v in env.items():
        os.environ.setdefault(k, v)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Stop the workers now: ``shutdown`` alone would wait for the running tasks to finish."""
    procs = list((getattr(pool, "_processes", None) or {}).values())  # no public API before Python 3.14
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=5)


def imap_processes(fn: Callable, tasks: Sequence[tuple], workers: int, *, context: str = "spawn",
                   preload: Sequence[str] = (), fresh: bool = False,
                   env: dict[str, str] | None = None) -> Iterator[tuple[int, Future]]:
    """``fn(*task)`` for every task in a pool of ``workers`` processes of multiprocessing
    ``context``; yields (index of the task, its finished future) as each finishes.

    ``preload``: modules a forkserver imports once. ``fresh``: every task in a new worker (a
    forkserver's cheap fork), so no task sees what another left in its process (OMPL's global
    generator). ``env``: the workers' environment (:data:`SINGLE_THREADED`).
    """
    if not tasks:
        return
    ctx = multiprocessing.get_context(context)
    if preload:
        ctx.set_forkserver_preload(list(preload))  # ignored once the server runs
    workers = max(1, min(workers, len(tasks)))
    if fresh and not RECYCLES:
        yield from _one_pool_per_task(fn, tasks, workers, ctx, env)
        return
    with environment(env):
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                                   **({"max_tasks_per_child": 1} if fresh else {}))
        pending = {pool.submit(fn, *task): i for i, task in enumerate(tasks)}  # spawns the workers
    clean = False
    try:
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                i = pending.pop(fut)
                if isinstance(fut.exception(), BrokenProcessPool):
                    raise WorkerDied("a worker process died (killed, out of memory, or a crash in native code)")
                yield i, fut
        clean = True
    finally:
        if not clean:
            # No Future.cancel() here: Python 3.11's pool then fails on cancelled futures while it
            # marks the rest broken. Killed workers break the pool, which ends its manager thread.
            _terminate(pool)
        pool.shutdown(wait=True)


def _one_pool_per_task(fn, tasks, workers, ctx, env) -> Iterator[tuple[int, Future]]:
    """``fresh`` before Python 3.11 (no ``max_tasks_per_child``): a one-worker pool per task, at
    most ``workers`` at a time."""
    queue, running = list(enumerate(tasks)), {}
    try:
        while queue or running:
            while queue and len(running) < workers:
                i, task = queue.pop(0)
                with environment(env):
                    pool = ProcessPoolExecutor(max_workers=1, mp_context=ctx, initializer=_init_worker)
                    running[pool.submit(fn, *task)] = (i, pool)
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in done:
                i, pool = running.pop(fut)
                pool.shutdown(wait=True)
                if isinstance(fut.exception(), BrokenProcessPool):
                    raise WorkerDied("a worker process died (killed, out of memory, or a crash in native code)")
                yield i, fut
    finally:
        for _, pool in running.values():
            _terminate(pool)
            pool.shutdown(wait=True)

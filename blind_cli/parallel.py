"""Local worker processes: the one process pool behind every parallel loop (benchmark episodes,
demonstrations). Results come back as each task finishes; Ctrl-C reaches the parent alone, which
stops the workers; a worker that dies (killed, out of memory, a crash in native code) costs its own
task alone — that task's future holds a :class:`WorkerDied` error, the others run on — never a hang.

``concurrent.futures.ProcessPoolExecutor`` marks every pending task broken when one worker dies,
and ``multiprocessing.Pool`` waits for the lost task forever. Here each worker runs one task at a
time over its own pipe, and the parent waits on the pipes and the processes together: an answer is
the task's result; a process that ends without answering is that task's :class:`WorkerDied`, and a
new worker takes the next task. When the caller stops early (Ctrl-C, SIGTERM under the ``blind``
command, an exception, a closed generator) the workers are terminated, and on Linux the kernel
kills them if the parent itself is killed: none outlives a run.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Any

from blind_cli.errors import BlindError

# Single-threaded BLAS in workers: J workers share the cores, and a BLAS reduction's rounding
# must not depend on how many threads happened to run it.
SINGLE_THREADED = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


class WorkerDied(BlindError):
    """A worker process vanished (killed, out of memory, or crashed in native code)."""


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
        for k, old in saved.items():
            if old is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = old


def _die_with_parent() -> None:
    """Linux: the kernel kills this worker when the parent process dies, even by SIGKILL."""
    if sys.platform.startswith("linux"):
        import ctypes

        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def _serve(conn, fn: Callable) -> None:
    """A worker: ``fn(*task)`` for every task the parent sends, until it sends None or goes away.
    Answers (True, result) or (False, the exception)."""
    # Ctrl-C reaches the whole process group: the parent alone handles it (and stops the workers).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent()
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        try:
            answer = (True, fn(*task))
        except Exception as exc:
            answer = (False, exc)
        try:
            conn.send(answer)
        except Exception as exc:  # a result or an exception that does not pickle
            conn.send((False, RuntimeError(f"the worker's answer did not pickle: {type(exc).__name__}: {exc}")))


@dataclass
class _Worker:
    process: Any
    conn: Any
    task: int | None = None  # index of the task it runs

    def died(self) -> WorkerDied:
        self.process.join(timeout=5)
        code = self.process.exitcode
        how = (
            f"by {signal.Signals(-code).name}"
            if code is not None and code < 0 and -code in signal.valid_signals()
            else f"with exit code {code}"
        )
        return WorkerDied(
            f"the worker process running it died {how} (killed, out of memory, or a crash in native code)"
        )


def _start(ctx, fn: Callable, env: dict[str, str] | None) -> _Worker:
    parent, child = ctx.Pipe()
    with environment(env):
        process = ctx.Process(target=_serve, args=(child, fn), daemon=True)
        process.start()
    child.close()
    return _Worker(process, parent)


def _stop(pool: list[_Worker]) -> None:
    """Idle workers are told to finish, busy ones terminated (their tasks are not reported)."""
    for w in pool:
        if w.process.is_alive():
            if w.task is None:
                with contextlib.suppress(OSError):
                    w.conn.send(None)
            else:
                w.process.terminate()
    for w in pool:
        w.process.join(timeout=5)
        if w.process.is_alive():
            w.process.kill()
            w.process.join()
        w.conn.close()


def imap_processes(
    fn: Callable,
    tasks: Sequence[tuple],
    workers: int,
    *,
    context: str = "spawn",
    preload: Sequence[str] = (),
    fresh: bool = False,
    env: dict[str, str] | None = None,
) -> Iterator[tuple[int, Future]]:
    """``fn(*task)`` for every task in a pool of ``workers`` processes of multiprocessing
    ``context``; yields (index of the task, its finished future) as each finishes. The future of a
    task whose worker died holds a :class:`WorkerDied`; the other tasks run on.

    ``preload``: modules a forkserver imports once. ``fresh``: every task in a new worker (a
    forkserver's cheap fork), so no task sees what another left in its process (OMPL's global
    generator). ``env``: the workers' environment (:data:`SINGLE_THREADED`).
    """
    from multiprocessing.connection import wait as ready

    if not tasks:
        return
    ctx = multiprocessing.get_context(context)
    if preload:
        ctx.set_forkserver_preload(list(preload))  # ignored once the server runs
    queue = deque(range(len(tasks)))
    pool: list[_Worker] = []
    try:
        pool = [_start(ctx, fn, env) for _ in range(max(1, min(workers, len(tasks))))]

        def assign(k: int) -> None:
            while queue:
                w = pool[k]
                w.task = queue.popleft()
                try:
                    w.conn.send(tuple(tasks[w.task]))
                    return
                except OSError:  # it died while idle: the task goes back, a new worker takes it
                    queue.appendleft(w.task)
                    w.task = None
                    w.conn.close()
                    pool[k] = _start(ctx, fn, env)
            pool[k].task = None

        for k in range(len(pool)):
            assign(k)
        while any(w.task is not None for w in pool):
            handles = {}
            for k, w in enumerate(pool):
                if w.task is not None:
                    handles[w.conn] = handles[w.process.sentinel] = k
            for k in sorted({handles[h] for h in ready(list(handles))}):
                w, answered = pool[k], False
                fut: Future = Future()
                if w.conn.poll():  # an answer first: a worker that answered and then died did answer
                    try:
                        ok, value = w.conn.recv()
                        fut.set_result(value) if ok else fut.set_exception(value)
                        answered = True
                    except EOFError:
                        pass
                    except Exception as exc:  # e.g. a result that did not unpickle
                        fut.set_exception(exc)
                        answered = True
                if not answered:
                    fut.set_exception(w.died())
                i, w.task = w.task, None
                assert i is not None  # only workers holding a task are waited on
                if fresh and w.process.is_alive():
                    _stop([w])
                if not w.process.is_alive() and queue:
                    w.conn.close()
                    pool[k] = _start(ctx, fn, env)
                yield i, fut
                assign(k)
    finally:
        _stop(pool)

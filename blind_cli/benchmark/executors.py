"""Executors: run jobs in a local spawn-context process pool or as Ray tasks, yielding (job, row)
as each finishes. A job is anything with ``arguments()``; each worker calls ``work(*job.arguments())``
(default: :func:`~blind_cli.benchmark.worker.run_episode` on an
:class:`~blind_cli.benchmark.worker.EpisodeJob`) and ``failed(job, exc)`` makes the row of a job that
failed outside it. Workers run single-threaded BLAS, so a reduction's rounding does not depend on how
many threads ran it."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from typing import Any, Protocol, TypeVar

from blind_cli.benchmark.worker import error_row, run_episode
from blind_cli.errors import BlindError
from blind_cli.parallel import SINGLE_THREADED as WORKER_ENV, WorkerDied, imap_processes

__all__ = ["WORKER_ENV", "WorkerDied", "check_executor", "execute", "run_process_pool", "run_ray"]


class Job(Protocol):
    def arguments(self) -> tuple: ...


J = TypeVar("J", bound=Job)  # an EpisodeJob, a plan-benchmark's PlanJob


def run_process_pool(
    jobs: list[J],
    workers: int,
    work: Callable[..., dict] = run_episode,
    failed: Callable[[Any, BaseException], dict] = error_row,
) -> Iterator[tuple[J, dict]]:
    """Run ``jobs`` in a spawn-context process pool (:func:`blind_cli.parallel.imap_processes`,
    single-threaded BLAS); yield (job, result) as each finishes. A job that failed outside ``work``
    (its worker died, its result did not unpickle) is ``failed(job, exc)``, an error row: the run goes on."""
    for i, fut in imap_processes(work, [job.arguments() for job in jobs], workers, env=WORKER_ENV):
        try:
            row = fut.result()
        except Exception as exc:  # e.g. a result that did not unpickle
            row = failed(jobs[i], exc)
        yield jobs[i], row


def run_ray(
    jobs: list[J],
    workers: int | None,
    address: str | None,
    work: Callable[..., dict] = run_episode,
    failed: Callable[[Any, BaseException], dict] = error_row,
) -> Iterator[tuple[J, dict]]:
    """The same jobs as Ray tasks (one CPU each), on the cluster at ``address`` or a local one.

    The scenario and roadmap paths must be readable on every node (a shared filesystem).
    """
    try:
        import ray
    except ImportError:
        raise BlindError("executor 'ray' needs the ray extra: pip install 'blind[ray]'") from None
    if not jobs:
        return
    started = not ray.is_initialized()
    if started:
        ray.init(
            address=address, runtime_env={"env_vars": dict(WORKER_ENV)}, ignore_reinit_error=True, log_to_driver=False
        )
    remote = ray.remote(num_cpus=1)(work)
    window = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
    queue = list(jobs)
    pending: dict[Any, J] = {}
    clean = False
    try:
        while queue or pending:
            while queue and len(pending) < window:
                job = queue.pop(0)
                pending[remote.remote(*job.arguments())] = job
            done, _ = ray.wait(list(pending), num_returns=1)
            job = pending.pop(done[0])
            try:
                row = ray.get(done[0])
            except Exception as exc:  # the worker died or the task failed outside its work function
                row = failed(job, exc)
            yield job, row
        clean = True
    finally:
        if not clean:
            for ref in pending:
                ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def check_executor(executor: str) -> None:
    """Fail at once (before a roadmap is built) on an unknown executor or a missing ray."""
    if executor not in ("process", "ray"):
        raise BlindError(f"--executor: unknown executor {executor!r}; expected process or ray")
    if executor == "ray":
        import importlib.util

        if importlib.util.find_spec("ray") is None:
            raise BlindError("executor 'ray' needs the ray extra: pip install 'blind[ray]'")


def execute(
    jobs: list[J],
    executor: str = "process",
    workers: int | None = None,
    address: str | None = None,
    work: Callable[..., dict] = run_episode,
    failed: Callable[[Any, BaseException], dict] = error_row,
) -> Iterator[tuple[J, dict]]:
    if executor == "process":
        return run_process_pool(jobs, workers or os.cpu_count() or 1, work, failed)
    if executor == "ray":
        return run_ray(jobs, workers, address, work, failed)
    raise BlindError(f"--executor: unknown executor {executor!r}; expected process or ray")

"""The one local process pool: results as they finish, fresh workers when asked, a dead worker is an error."""

from __future__ import annotations

import os
import signal

import pytest

from blind_cli import parallel
from blind_cli.parallel import WorkerDied, imap_processes


def pid_and(x: int) -> tuple[int, int]:
    return os.getpid(), x * x


def die(x: int) -> None:
    os.kill(os.getpid(), signal.SIGKILL)


@pytest.mark.parametrize("recycles", [True, False], ids=["max_tasks_per_child", "one pool per task"])
def test_fresh_workers_run_every_task_in_its_own_process(monkeypatch, recycles):
    if recycles and not parallel.RECYCLES:
        pytest.skip("Python < 3.11 has no max_tasks_per_child")
    monkeypatch.setattr(parallel, "RECYCLES", recycles)
    out = {i: fut.result() for i, fut in imap_processes(pid_and, [(x,) for x in range(4)], 2, fresh=True)}
    assert sorted(out) == [0, 1, 2, 3] and [out[i][1] for i in range(4)] == [0, 1, 4, 9]
    assert len({pid for pid, _ in out.values()}) == 4 and os.getpid() not in {pid for pid, _ in out.values()}


def test_a_dead_worker_is_an_error_not_a_hang():
    with pytest.raises(WorkerDied, match="died"):
        list(imap_processes(die, [(1,), (2,)], 2))

"""The one local process pool: results as they finish, fresh workers when asked, a dead worker is an
error for its own task (tests/test_interrupts.py: the others run on; Ctrl-C and SIGTERM)."""

import os
import signal

import pytest

from blind_cli.parallel import WorkerDied, imap_processes


def pid_and(x: int) -> tuple[int, int]:
    return os.getpid(), x * x


def die(x: int) -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def test_fresh_workers_run_every_task_in_its_own_process():
    out = {i: fut.result() for i, fut in imap_processes(pid_and, [(x,) for x in range(4)], 2, fresh=True)}
    assert sorted(out) == [0, 1, 2, 3] and [out[i][1] for i in range(4)] == [0, 1, 4, 9]
    assert len({pid for pid, _ in out.values()}) == 4 and os.getpid() not in {pid for pid, _ in out.values()}


def test_a_dead_worker_is_an_error_not_a_hang():
    futures = dict(imap_processes(die, [(1,), (2,)], 2))
    for fut in futures.values():
        with pytest.raises(WorkerDied, match="died"):
            fut.result()

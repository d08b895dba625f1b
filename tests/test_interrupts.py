"""Signals and dying workers (issue 16): SIGTERM stops the workers and keeps what finished (a re-run
resumes); a worker killed with SIGKILL costs its own job only — an error row, and the run goes on."""

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from blind_cli.benchmark.store import ResultsStore
from blind_cli.parallel import WorkerDied, imap_processes
from blind_cli.scenario import BUNDLED


def square_or_die(n: int) -> tuple[int, int]:
    """Task 3 kills its own worker, the way the OOM killer or ``kill -9`` would."""
    if n == 3:
        os.kill(os.getpid(), signal.SIGKILL)
    return n * n, os.getpid()


def slow(n: int) -> int:
    time.sleep(30)
    return n


def test_a_worker_killed_during_its_task_costs_that_task_alone():
    futures = dict(imap_processes(square_or_die, [(i,) for i in range(7)], 2))
    assert sorted(futures) == list(range(7))
    with pytest.raises(WorkerDied, match="the worker process running it died by SIGKILL"):
        futures[3].result()
    assert all(futures[i].result()[0] == i * i for i in futures if i != 3)


def test_fresh_workers_run_one_task_each_even_after_a_death():
    futures = dict(imap_processes(square_or_die, [(i,) for i in (0, 1, 3, 4, 5)], 2, fresh=True))
    pids = [futures[k].result()[1] for k in (0, 1, 3, 4)]  # (index 2 is the task that kills its worker)
    assert len(set(pids)) == 4 and os.getpid() not in pids


def test_an_interrupted_pool_terminates_its_busy_workers():
    import multiprocessing

    def interrupt(signum, frame):
        raise KeyboardInterrupt  # what Ctrl-C, or SIGTERM under the blind command, raises

    previous = signal.signal(signal.SIGALRM, interrupt)
    try:
        signal.alarm(3)
        with pytest.raises(KeyboardInterrupt):
            for _ in imap_processes(slow, [(i,) for i in range(4)], 2):
                pass
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    assert multiprocessing.active_children() == []  # terminated, not waited for (each task sleeps 30 s)


def _descendants(pid: int) -> set[int]:
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        for task in Path(f"/proc/{p}/task").glob("*"):
            try:
                kids = [int(c) for c in (task / "children").read_text().split()]
            except OSError:
                continue
            out.update(kids)
            todo.extend(kids)
    return out


def _alive(pids: set[int]) -> set[int]:
    alive = set()
    for p in pids:
        try:
            state = Path(f"/proc/{p}/stat").read_text().split(") ")[-1].split()[0]
        except OSError:
            continue
        if state != "Z":
            alive.add(p)
    return alive


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    """fetch_box made small (p-trajopt needs no roadmap): 64 × 48 rays, 9 waypoints, a cheap TrajOpt."""
    data = yaml.safe_load((BUNDLED / "fetch_box.yaml").read_text())
    data["name"] = "tiny_box"
    data["sensor"] = {**data.get("sensor", {}), "width": 64, "height": 48}
    data["planner"] = {**data.get("planner", {}), "waypoints": 9, "options": {"restarts": 0, "max_iterations": 15}}
    path = tmp_path_factory.mktemp("scenario") / "tiny_box.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _benchmark(tiny: Path, out: Path, problems: int) -> subprocess.Popen:
    cmd = [
        sys.executable,
        "-m",
        "blind_cli",
        "benchmark",
        str(tiny),
        "-m",
        "p-trajopt",
        "-n",
        str(problems),
        "-q",
        "2",
        "--jobs",
        "2",
        "-o",
        str(out),
    ]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


def _stored(out: Path) -> int:
    try:
        with sqlite3.connect(f"file:{out / 'results.sqlite'}?mode=ro", uri=True) as db:
            return db.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]
    except sqlite3.Error:
        return 0


def _wait_for_episodes(proc: subprocess.Popen, out: Path, n: int = 1) -> None:
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and proc.poll() is None and _stored(out) < n:
        time.sleep(0.1)
    assert proc.poll() is None, proc.communicate()


def test_sigterm_to_a_benchmark_stops_its_workers_and_a_rerun_resumes(tiny, tmp_path):
    out = tmp_path / "run"
    proc = _benchmark(tiny, out, 6)
    _wait_for_episodes(proc, out)
    workers = _descendants(proc.pid)
    assert workers
    os.kill(proc.pid, signal.SIGTERM)  # the parent only, as `kill PID` or a job scheduler does
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    assert "run the same command again to resume" in " ".join(stdout.split())
    for _ in range(100):
        if not _alive(workers):
            break
        time.sleep(0.1)
    assert _alive(workers) == set()  # none orphaned
    kept = _stored(out)
    assert 1 <= kept < 6

    again = _benchmark(tiny, out, 6)
    stdout, stderr = again.communicate(timeout=600)
    assert again.returncode == 0, stderr
    assert f"{kept} episodes already in" in " ".join(stdout.split())
    with ResultsStore.open(out) as store:
        rows = [e for e in store.episodes() if e["method"] == "p-trajopt"]
    assert sorted(e["seed"] for e in rows) == list(range(6)) and all(e["error"] is None for e in rows)


def test_a_benchmark_worker_killed_with_sigkill_is_an_error_row_and_the_run_goes_on(tiny, tmp_path):
    out = tmp_path / "run"
    proc = _benchmark(tiny, out, 4)
    _wait_for_episodes(proc, out)
    workers = [
        p
        for p in _descendants(proc.pid)
        if "spawn_main" in Path(f"/proc/{p}/cmdline").read_bytes().decode(errors="replace")
    ]
    assert workers
    os.kill(workers[0], signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr
    with ResultsStore.open(out) as store:
        rows = [e for e in store.episodes() if e["method"] == "p-trajopt"]
    assert sorted(e["seed"] for e in rows) == [0, 1, 2, 3]  # every episode has its row
    died = [e for e in rows if e["error"] is not None]
    assert len(died) <= 1 and all("died by SIGKILL" in e["error"] for e in died)

    again = _benchmark(tiny, out, 4)  # a re-run retries the error row
    assert again.communicate(timeout=600)[1] is not None and again.returncode == 0
    with ResultsStore.open(out) as store:
        assert all(e["error"] is None for e in store.episodes() if e["method"] == "p-trajopt")

"""The paper's experiment (Sec. IV): runner (plans and runs a benchmark command), worker (one
episode), executors (process pool, Ray), config (what an episode is stored under), progress (the
live bar), store (SQLite), report (Table I, Fig. 4)."""

from blind_cli.benchmark.executors import execute  # noqa: F401
from blind_cli.benchmark.runner import BenchmarkRun, plan_benchmark, run_benchmark  # noqa: F401
from blind_cli.benchmark.store import ResultsStore  # noqa: F401
from blind_cli.benchmark.worker import EpisodeJob, run_episode  # noqa: F401
from blind_cli.loop import EpisodeStreams  # noqa: F401

"""The paper's experiment (Sec. IV): runner (executors), store (SQLite), report (Table I, Fig. 4)."""

from blind_cli.benchmark.runner import (  # noqa: F401
    BenchmarkRun,
    EpisodeJob,
    EpisodeStreams,
    execute,
    plan_benchmark,
    run_benchmark,
    run_episode,
)
from blind_cli.benchmark.store import ResultsStore  # noqa: F401

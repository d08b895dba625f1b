"""The one timer of the benchmark scripts: the median wall time of repeated calls."""

import time

import numpy as np


def median_seconds(fn, repeats: int, warmup: bool = False, clock=time.perf_counter) -> float:
    """``clock=time.process_time``: the CPU time the process got, which a loaded machine inflates far less."""
    if warmup:
        fn()
    times = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return float(np.median(times))

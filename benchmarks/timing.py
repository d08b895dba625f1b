"""The one timer of the benchmark scripts: the median wall time of repeated calls."""

import time

import numpy as np


def median_seconds(fn, repeats: int, warmup: bool = False) -> float:
    if warmup:
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))

"""Helpers shared by the benchmarks (imported as ``benchlib``: each bench script runs as
``python bench/<name>.py``, so this folder is on ``sys.path``)."""

import time

import numpy as np


def pct(values, q):
    """The ``q``-th percentile of ``values`` (NaN for none)."""
    return float(np.percentile(np.asarray(values, dtype=float), q)) if len(values) else float('nan')


def rate(fn, seconds, check_every=100):
    """Calls of ``fn`` per second, calling it for about ``seconds``."""
    n = 0
    t0 = time.perf_counter()
    deadline = t0 + seconds
    while True:
        fn()
        n += 1
        if n % check_every == 0 and time.perf_counter() >= deadline:
            break
    return n / (time.perf_counter() - t0)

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


def sleep_lateness(seconds=3.0, period=0.01):
    """How late a plain ``time.sleep`` to 10 ms deadlines wakes up on this machine now: the floor
    under every real-time number (a noisy virtual machine shows up here first).  Returns
    ``(p50, p99, max)`` in ms."""
    late = []
    t = time.monotonic()
    for _ in range(int(seconds / period)):
        t += period
        d = t - time.monotonic()
        if d > 0:
            time.sleep(d)
        late.append(time.monotonic() - t)
    a = np.asarray(late) * 1e3
    return float(np.percentile(a, 50)), float(np.percentile(a, 99)), float(a.max())

"""Helpers shared by the benchmark scripts: timing and a header describing the machine."""

from __future__ import annotations

import os
import platform
import time


def best_of(fn, repeat: int = 7, number: int = 1) -> tuple[float, float]:
    """(best, median) wall time in seconds of ``fn()`` over ``repeat`` rounds of ``number`` calls."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    times.sort()
    return times[0], times[len(times) // 2]


def header(title: str) -> None:
    import numba
    import numpy as np

    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(f"== {title}")
    print(f"   python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, "
          f"{os.cpu_count()} cores, numba threads {numba.get_num_threads()}, "
          f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print("   (the machine may be shared: compare the ratios, measured in the same run, more than the times)")

"""Timing primitives shared by the benchmark scripts.

Every timing is ``time.perf_counter`` around a loop of many calls with the garbage collector
paused (as ``timeit`` does). Kernels that are compared run back to back in rounds, in an order
that rotates from round to round, so that they see the same machine load; the reported value is
the median over rounds and ratios are medians of per-round ratios.
"""

from __future__ import annotations

import argparse
import gc
import itertools
import json
import os
import platform
import statistics
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import elastic_pin as ep

Kernel = tuple[Callable[..., Any], tuple[Any, ...]]


def loop_seconds(fn: Callable[..., Any], args: tuple[Any, ...], calls: int) -> float:
    """Wall time of ``calls`` back-to-back calls ``fn(*args)``, garbage collector paused."""
    repeat = itertools.repeat(None, calls)
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        start = time.perf_counter()
        for _ in repeat:
            fn(*args)
        return time.perf_counter() - start
    finally:
        if gc_was_enabled:
            gc.enable()


def calls_for(kernel: Kernel, seconds: float) -> int:
    """Number of calls whose loop lasts about ``seconds`` (at least 1000)."""
    fn, args = kernel
    loop_seconds(fn, args, 200)  # warm caches
    per_call = loop_seconds(fn, args, 2000) / 2000
    return max(1000, int(seconds / per_call))


def stats(samples: Sequence[float]) -> dict[str, Any]:
    """Median, min, max and all samples."""
    return {
        "median": statistics.median(samples),
        "min": min(samples),
        "max": max(samples),
        "samples": list(samples),
    }


def rotated(items: Sequence[Any], k: int) -> list[Any]:
    """``items`` rotated left by ``k``."""
    k %= len(items)
    return list(items[k:]) + list(items[:k])


def paired_us(kernels: dict[str, Kernel], repeats: int, seconds: float) -> dict[str, list[float]]:
    """µs per call of each kernel, one sample per round, kernels interleaved within a round."""
    calls = {name: calls_for(k, seconds) for name, k in kernels.items()}
    names = list(kernels)
    out: dict[str, list[float]] = {name: [] for name in names}
    for r in range(repeats):
        for name in rotated(names, r):
            fn, args = kernels[name]
            out[name].append(1e6 * loop_seconds(fn, args, calls[name]) / calls[name])
    return out


def median_ratio(num: Sequence[float], den: Sequence[float]) -> float:
    """Median of the per-round ratios num/den."""
    return statistics.median(a / b for a, b in zip(num, den, strict=True))


def meta(quick: bool, **extra: Any) -> dict[str, Any]:
    """Versions, machine and load at the start of a run."""
    try:
        load: tuple[float, float, float] | None = os.getloadavg()
    except OSError:  # not on every platform
        load = None
    return {
        "quick": quick,
        "statistic": "median over rounds (min also recorded); ratios: median of per-round ratios",
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pinocchio": pin.__version__,
        "elastic_pin": ep.__version__,
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
        "loadavg_start": load,
        "timestamp": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        **extra,
    }


def json_default(obj: Any) -> Any:
    """JSON encoder hook for numpy scalars."""
    if isinstance(obj, np.floating | np.integer):
        return obj.item()
    if isinstance(obj, np.bool_):
        return bool(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def parse_args(doc: str, default_json: Path, argv: Sequence[str] | None) -> argparse.Namespace:
    """The command line every benchmark takes: ``[--quick] [--json PATH]``."""
    parser = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="short CI smoke run")
    parser.add_argument(
        "--json", type=Path, default=default_json, help=f"output file (default {default_json})"
    )
    return parser.parse_args(argv)


def write_json(path: Path, payload: dict[str, Any]) -> None:
    """Write the results (folder created) and say where."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(payload, indent=2, default=json_default) + "\n")
    print(f"\nwrote {path}")

"""Bit-reproducible numerics: a spec gives the same bits however the machine is set up.

Multi-threaded BLAS splits its sums differently for different thread counts, so the last
bits of an eigenvalue or a minimizer's result depend on how many threads BLAS runs (Dask
workers, for one, run BLAS on one thread; a plain process uses every core). Designs are
therefore computed with BLAS on one thread, which for matrices of this size (tens of
states) is also the fastest: more threads only add synchronization, and with parallel
batch jobs they oversubscribe the cores.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import ParamSpec, TypeVar

from threadpoolctl import threadpool_limits

P = ParamSpec("P")
R = TypeVar("R")


def single_threaded_blas(func: Callable[P, R]) -> Callable[P, R]:
    """Decorate ``func`` to run with BLAS limited to one thread (restored afterwards)."""

    @functools.wraps(func)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with threadpool_limits(limits=1, user_api="blas"):
            return func(*args, **kwargs)

    return wrapper

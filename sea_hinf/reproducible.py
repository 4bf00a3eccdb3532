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
import sys
import threading
from collections.abc import Callable
from typing import ParamSpec, TypeVar

from threadpoolctl import ThreadpoolController

P = ParamSpec("P")
R = TypeVar("R")

_state = threading.local()  # depth: decorated calls running in this thread
_controllers: dict[int, ThreadpoolController] = {}


def single_threaded_blas(func: Callable[P, R]) -> Callable[P, R]:
    """Decorate ``func`` to run with BLAS limited to one thread (restored afterwards).

    Only the outermost decorated call sets the limit: the inner ones (a design inside a
    comparison, say) run under it. Finding the loaded BLAS libraries costs about a
    millisecond, ten times a design's, so it is done once per set of loaded modules (a
    module imported later may load another BLAS).
    """

    @functools.wraps(func)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        depth = getattr(_state, "depth", 0)
        if depth:
            return func(*args, **kwargs)
        _state.depth = 1
        try:
            with _controller().limit(limits=1, user_api="blas"):
                return func(*args, **kwargs)
        finally:
            _state.depth = 0

    return wrapper


def _controller() -> ThreadpoolController:
    """The BLAS libraries loaded now (cached while no module has been imported since)."""
    key = len(sys.modules)
    if key not in _controllers:
        _controllers.clear()
        _controllers[key] = ThreadpoolController()
    return _controllers[key]

"""A design's files do not depend on how many threads BLAS runs (Dask workers use one)."""

from __future__ import annotations

import json

from threadpoolctl import threadpool_limits

from sea_hinf.outputs.report import build_report
from sea_hinf.pipeline import design
from tests.conftest import spec_with


def test_report_bits_do_not_depend_on_blas_threads():
    spec = spec_with(3000, requirements={"passive": True, "min_sample_rate": 20000.0})
    reports = []
    for threads in (2, 1):
        with threadpool_limits(limits=threads, user_api="blas"):
            result = design(spec)
            reports.append(json.dumps(build_report(result)))
    assert reports[0] == reports[1]


def test_blas_runs_on_one_thread_inside_and_is_restored_after():
    from threadpoolctl import threadpool_info

    from sea_hinf.reproducible import single_threaded_blas

    def blas_threads() -> set[int]:
        return {lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"}

    inner = single_threaded_blas(blas_threads)
    outer = single_threaded_blas(lambda: (blas_threads(), inner(), blas_threads()))
    with threadpool_limits(limits=2, user_api="blas"):
        assert outer() == ({1}, {1}, {1})  # the nested call runs under the outer limit
        assert blas_threads() == {2}

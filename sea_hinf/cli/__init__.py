"""The ``seahinf`` command line (the only importer of typer); see :mod:`sea_hinf.cli.common`.

Each command lives in the module named for it and registers itself on the shared ``app``.

The command's numerics run with BLAS on one thread (:mod:`sea_hinf.reproducible`), so
OpenBLAS is asked for one thread before numpy loads it (unless the user set a count): its
thread pool would only busy-wait, about 0.2 s of CPU per process and per batch worker,
taking the other core from a second batch job.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before any import of numpy

from sea_hinf.cli import design  # noqa: I001, F401  (registers synth, validate, init, schema first)
from sea_hinf.cli import compare, batch, sweep, schedule, tune  # noqa: F401  (then these, in order)
from sea_hinf.cli.common import app, main

__all__ = ["app", "main"]

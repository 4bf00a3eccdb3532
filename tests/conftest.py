"""Shared fixtures: the paper's specs and their designs, computed once per session."""

from __future__ import annotations

import re
import shutil
import subprocess
from functools import cache
from pathlib import Path

import pytest

from sea_hinf.loading import load_spec
from sea_hinf.pipeline import design
from sea_hinf.results import Design
from sea_hinf.spec import Spec

ROOT = Path(__file__).resolve().parent.parent
SPECS = ROOT / "specs"
PAPER_STIFFNESS = (300, 3000, 4500)


def paper_spec(k_des: int) -> Spec:
    """The paper's spec for target stiffness ``k_des`` (from ``specs/``)."""
    return load_spec(SPECS / f"paper-k{k_des}.yaml")


@cache
def paper_design(k_des: int) -> Design:
    """The verified design of a paper case, synthesized once per test session."""
    return design(paper_spec(k_des))


@cache
def k300_passive():
    """The passive design of ``specs/k300-passive.yaml`` (a few seconds), once per session.

    Tests that call it take the :func:`k300_passive_design` fixture (or sit in a module of
    :data:`SHARED_WORK`'s ``"compare"`` group), so that one worker computes it.
    """
    from sea_hinf.pipeline import design_safe

    return design_safe(load_spec(SPECS / "k300-passive.yaml"))


@pytest.fixture
def k300_passive_design():
    """:func:`k300_passive`, for a test that :func:`pytest_collection_modifyitems` groups."""
    return k300_passive()


def spec_with(k_des: int = 3000, **sections: dict) -> Spec:
    """A paper spec with some sections' fields replaced, e.g. ``weights={"sense": [...]}``."""
    data = paper_spec(k_des).model_dump()
    for section, fields in sections.items():
        if isinstance(fields, dict) and isinstance(data.get(section), dict):
            data[section] = {**data[section], **fields}
        else:
            data[section] = fields
    return Spec.model_validate(data)


@pytest.fixture(params=PAPER_STIFFNESS, ids=lambda k: f"k{k}")
def paper_case(request) -> Design:
    """Each paper case's design, as a parametrized fixture."""
    return paper_design(request.param)


SHARED_WORK = {
    "test_passive_design": "passive-design",
    "test_schedule": "schedule",
    "test_switching": "schedule",
    "test_schedule_files": "schedule",
    "test_compare": "compare",
    "test_passive_report": "compare",
}
"""Test modules whose tests share one expensive cached result (a passive design, the
schedule of ``tests.test_schedule.schedule_of``, the compare run of a module fixture): one
xdist group each, so that ``make test``'s workers (``--dist loadgroup``) compute it once,
not once per worker. ``"compare"`` also holds every user of :func:`k300_passive` (the
compare tables' third controller, the synth of ``specs/k300-passive.yaml``)."""
SHARED_FIXTURES = {"k300_passive_design": "compare"}
"""Fixtures of cached work whose tests elsewhere join the group of that work."""


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Put the tests of :data:`SHARED_WORK`'s modules on one worker per group."""
    for item in items:
        group = SHARED_WORK.get(item.module.__name__.rsplit(".", 1)[-1])
        for fixture, shared in SHARED_FIXTURES.items():
            if fixture in getattr(item, "fixturenames", ()):
                group = shared
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))


@pytest.fixture(scope="session", autouse=True)
def single_threaded_blas():
    """Run every test with BLAS on one thread, as seahinf's design route runs it.

    ``sea_hinf.reproducible`` limits ``design`` alone; the schedule, passive and switching
    routes ran on every core, where OpenBLAS threads on matrices of tens of states only
    spin, and with ``make test``'s two workers on two cores oversubscribe them (measured on
    a loaded machine: ``pipeline.schedule`` of two members 4.2 -> 1.1 s CPU). The libraries
    are imported first: the limit applies to the BLAS libraries loaded when it is set.
    """
    import scipy.linalg  # noqa: F401  (their BLAS libraries, loaded before the limit)
    import slycot  # noqa: F401
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield


COMPILER = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
"""The system C compiler the C-header tests use (they are skipped without one)."""


def compile_and_run(source: Path) -> str:
    """Compile ``source`` strictly (C99, -Wall -Wextra -Werror) beside it, run it, return stdout."""
    exe = source.with_suffix("")
    command = [COMPILER, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-o", str(exe)]
    subprocess.run([*command, str(source)], check=True, capture_output=True)
    return subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout


ACROSS_MACHINES = 3e-3
"""Relative tolerance of a reported figure across machines (BLAS kernels). The gamma search
takes another path where a kernel rounds differently: measured with OPENBLAS_CORETYPE
Haswell against Prescott on the paper's cases, gamma moved by 3.2e-4, tracking errors by
3.7e-4, the peak force by 2.2e-4, the margins by up to 1.1e-3; on one machine the bits are
the same (tests/test_reproducible.py)."""


def in_unimodular_coordinates(rng, A, steps: int, multiplier: int):
    """``U A U^-1`` for a random unimodular integer ``U``: ``steps`` elementary row
    additions, each by an integer of at most ``multiplier``. Every product is exact (entries
    below 2^20), so the result has exactly ``A``'s spectrum (the stability oracles' matrices).
    """
    import numpy as np

    n = len(A)
    U, U_inv = np.eye(n), np.eye(n)
    for _ in range(steps):
        i, j = rng.choice(n, 2, replace=False)
        step = np.eye(n)
        step[i, j] = int(rng.integers(-multiplier, multiplier + 1))
        U, U_inv = U @ step, (2 * np.eye(n) - step) @ U_inv
    assert np.array_equal(U @ U_inv, np.eye(n)) and np.max(np.abs(U)) < 2**20
    return U @ A @ U_inv


def coupled_circle_pair(rng, radius: float, coupling: float):
    """A pair at ``+-j radius`` or at ``radius`` and ``-radius``, coupled by ``coupling`` to a
    twin at radius ``1 - 2^-10``, with dyadic values inside below, in unimodular coordinates:
    an exact spectrum. On the circle (``radius`` 1) and coupled by 2^12 or more, the pair's
    condition puts its computed radius more than 1e-5 inside it."""
    import numpy as np
    from scipy import linalg

    pair = [np.array([[0.0, 1.0], [-1.0, 0.0]]), np.diag([1.0, -1.0])][int(rng.integers(0, 2))]
    inside = rng.choice([0.0, 0.25, -0.5, 0.75], int(rng.integers(1, 3)))
    A = linalg.block_diag(radius * pair, (1.0 - 2.0**-10) * pair, np.diag(inside))
    A[:2, 2:4] = (rng.integers(-2, 3, (2, 2)) + np.eye(2)) * coupling
    A[:4, 4:] = rng.integers(-2, 3, (4, len(inside)))
    A[4:, 4:] += np.triu(rng.integers(-2, 3, (len(inside), len(inside))), 1)
    return in_unimodular_coordinates(rng, A, 8, 1)


def rational_charpoly(A):  # -> flint.fmpq_poly
    """The characteristic polynomial of a float matrix, exactly, in rationals (no scaling):
    the tests' oracles' own, independent of :mod:`sea_hinf.hurwitz`'s integer one."""
    import flint

    rows = [[flint.fmpq(*value.as_integer_ratio()) for value in row] for row in A.tolist()]
    return flint.fmpq_mat(rows).charpoly() if len(A) else flint.fmpq_poly([1])


def is_exactly_schur(matrix) -> bool:
    """Whether every eigenvalue of ``matrix``, exactly as stored, lies inside the unit circle:
    the tests' discrete oracle, independent of :func:`sea_hinf.hurwitz.is_exactly_schur`
    (rationals and Routh's array alone: no scaling, no root enclosures). The exact
    rational characteristic polynomial ``p(z)`` is mapped by ``z = (1 + s) / (1 - s)`` (the
    disc onto the left half-plane) to ``q(s) = (1 - s)^n p((1 + s) / (1 - s))``, and Routh's
    array decides ``q``; a degree below ``n`` is a root at ``z = -1``, on the circle."""
    import flint
    import numpy as np

    from sea_hinf.hurwitz import _routh_positive

    A = np.asarray(matrix, dtype=float)
    if not np.all(np.isfinite(A)):
        return False
    n, p = len(A), rational_charpoly(A)
    plus, minus = flint.fmpq_poly([1, 1]), flint.fmpq_poly([1, -1])
    q = sum((p[k] * plus**k * minus ** (n - k) for k in range(n + 1)), flint.fmpq_poly([]))
    if q.degree() < n:
        return False
    coefficients = [q[k] for k in range(n, -1, -1)]
    return _routh_positive([c if coefficients[0] > 0 else -c for c in coefficients])


NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def numbers_in(text: str) -> list[float]:
    """Every decimal number in ``text`` (signs and exponents included), in order."""
    return [float(x) for x in NUMBER.findall(text)]


def assert_same_table(measured: str, quoted: str, rel: float = ACROSS_MACHINES) -> None:
    """Two markdown tables hold the same rows: equal words, numbers within ``rel``."""
    rows, lines = measured.strip().splitlines(), quoted.strip().splitlines()
    assert len(rows) == len(lines), (rows, lines)
    for row, line in zip(rows, lines, strict=True):
        assert NUMBER.sub("#", row) == NUMBER.sub("#", line), (row, line)
        for mine, theirs in zip(numbers_in(row), numbers_in(line), strict=True):
            assert mine == pytest.approx(theirs, rel=rel, abs=1e-12), (row, line)

"""How a batch ended: each spec's outcome, the batch's result and its summary document.

Read by the CLI (the terminal table, exit codes) and :mod:`sea_hinf.outputs.summary`
(``summary.json``, ``summary.md``, ``junit.xml``); built by :mod:`sea_hinf.batch`.
"""

from __future__ import annotations

from dataclasses import dataclass

from sea_hinf.isolation import Status

STATUSES = tuple(Status)
"""Every status a spec can end in, in display order."""


@dataclass(frozen=True)
class SpecOutcome:
    """How one spec of a batch ended.

    Attributes
    ----------
    source
        The spec file.
    label
        The output folder's name (unique in the batch), or the file's stem when the spec
        could not be read; JUnit test cases are named by it.
    status
        One of :data:`STATUSES`.
    message
        Why it did not pass (the missed requirements, the error); empty when it passed.
    folder
        The output folder relative to ``out`` when one was written, else None.
    norm
        The verified weighted closed-loop norm of the delivered controller (the passive
        design's with ``synthesis.passive``), when a controller was designed.
    checks
        The requirement checks as plain data (:meth:`sea_hinf.requirements.Check.as_dict`).
    seconds
        Wall-clock time of the spec's worker, s.
    note
        A remark that is no failure, e.g. that the spec's name is shared with other files.
    """

    source: str
    label: str
    status: Status
    message: str = ""
    folder: str | None = None
    norm: float | None = None
    checks: tuple[dict, ...] = ()
    seconds: float = 0.0
    note: str = ""

    def as_dict(self) -> dict:
        """Return the outcome as plain data for summary.json."""
        return {
            "source": self.source,
            "label": self.label,
            "status": Status(self.status).value,
            "message": self.message,
            "folder": self.folder,
            "norm": self.norm,
            "checks": list(self.checks),
            "seconds": round(self.seconds, 3),
            "note": self.note,
        }


@dataclass(frozen=True)
class BatchResult:
    """All outcomes of a batch, in the order of its spec files."""

    outcomes: list[SpecOutcome]
    interrupted: bool = False
    seconds: float = 0.0
    """Wall-clock time of the whole batch, s."""

    def counts(self) -> dict[str, int]:
        """Return the number of specs per status (every status present)."""
        return count_statuses(self.outcomes)

    def exit_code(self) -> int:
        """2 if any spec was invalid, else 1 if any did not pass, else 0; 130 if interrupted."""
        if self.interrupted:
            return 130
        statuses = {outcome.status for outcome in self.outcomes}
        if Status.INVALID in statuses:
            return 2
        return 1 if statuses - {Status.PASSED} else 0


def summary_document(result: BatchResult) -> dict:
    """Return the batch summary as plain data (the content of summary.json)."""
    return {
        "tool": "seahinf batch",
        "interrupted": result.interrupted,
        "exit_code": result.exit_code(),
        "seconds": round(result.seconds, 3),
        "counts": result.counts(),
        "total": len(result.outcomes),
        "specs": [outcome.as_dict() for outcome in result.outcomes],
    }


def count_statuses(outcomes: list[SpecOutcome]) -> dict[str, int]:
    """Return the number of outcomes per status, every status present."""
    counts = dict.fromkeys((status.value for status in STATUSES), 0)
    for outcome in outcomes:
        counts[Status(outcome.status).value] += 1
    return counts

"""The journal of a folder commit: every move written down before it is taken.

:mod:`sea_hinf.outputs.folder` moves seahinf's previous files out of a folder and the new
ones in. An error undoes the moves from memory; a kill -9 cannot, so each move is first
written (and flushed to disk) to the staging folder's :data:`JOURNAL`, and the next writer
replays a dead run's journal backwards (:func:`replay`) unless its last line is
:data:`COMMITTED`.
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

JOURNAL = "journal"
"""A staging folder's log of its moves, one JSON line each, written before the move."""
COMMITTED = ["committed"]
"""The journal's last line once every move of a commit is done."""


class Journal:
    """A commit's steps, in memory (to undo them on an error) and on disk (for kill -9).

    Each step is written and flushed to ``path`` before it is taken; :meth:`close` writes
    :data:`COMMITTED` when the last one is done.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.steps: list[tuple[str, Path, Path]] = []
        self._file = path.open("a", encoding="utf-8")

    def take(self, action: str, source: Path, destination: Path) -> None:
        """Log a step before it is taken, then keep it for :func:`undo`."""
        self._file.write(json.dumps([action, str(source), str(destination)]) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())
        self.steps.append((action, source, destination))

    def close(self, committed: bool) -> None:
        """Close the log, with :data:`COMMITTED` as its last line when every step is done."""
        if committed:
            self._file.write(json.dumps(COMMITTED) + "\n")
        self._file.close()


def move(source: Path, destination: Path, journal: Journal) -> None:
    journal.take("move", source, destination)
    source.rename(destination)


def do(journal: Journal, action: str, path: Path) -> None:
    journal.take(action, path, path)
    path.mkdir() if action == "mkdir" else path.rmdir()


def replay(staging: Path) -> None:
    """Undo, newest first, the moves a dead run's journal in ``staging`` records.

    Nothing when the journal ends with :data:`COMMITTED` (the commit was complete) or
    there is no journal (no move was begun); a line cut short by the kill is a move that
    was not taken.
    """
    try:
        lines = (staging / JOURNAL).read_text(encoding="utf-8").splitlines()
    except OSError:
        return
    steps = []
    for line in lines:
        try:
            step = json.loads(line)
        except ValueError:
            break
        if step == COMMITTED:
            return
        steps.append((step[0], Path(step[1]), Path(step[2])))
    undo(steps)


def undo(steps: list[tuple[str, Path, Path]]) -> None:
    """Reverse the steps, newest first (best effort: a failed step is skipped).

    A move goes back only while its destination exists and its source does not, so that
    replaying a journal a second time (a recovery killed in turn) moves nothing twice.
    """
    for action, source, destination in reversed(steps):
        with contextlib.suppress(OSError):
            if action == "move":
                if exists(destination) and not exists(source):
                    destination.rename(source)
            elif action == "mkdir":
                source.rmdir()
            else:
                source.mkdir()


def exists(path: Path) -> bool:
    return path.exists() or path.is_symlink()

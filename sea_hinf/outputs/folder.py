"""Atomic output folders: a run's results appear complete or not at all.

A folder is filled in a temporary sibling (``.NAME.*.tmp``) and renamed into place only
when complete, so an interrupted or failed run leaves no partial folder and never
destroys the previous good output. An existing folder is replaced only when seahinf
wrote it (it holds one of :data:`MARKERS`, or only folders that do) or it is empty;
anything else needs ``force``.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from sea_hinf.errors import OutputError

MARKERS = ("report.json", "summary.json", "comparison.json", "sweep.json")
T = TypeVar("T")


def write_folder_atomically(target: Path, fill: Callable[[Path], T], force: bool = False) -> T:
    """Create ``target`` with the contents ``fill(tmp)`` writes into a temporary folder.

    Raises
    ------
    OutputError
        ``target`` exists, is not a seahinf output and ``force`` is not set, or the
        parent folder cannot be written.
    """
    target = Path(target)
    check_replaceable(target, force)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
        tmp.chmod(0o777 & ~_umask())  # mkdtemp makes it private; outputs are for sharing
    except OSError as exc:
        raise OutputError(f"{target.parent}: cannot write output: {exc.strerror or exc}") from None
    try:
        result = fill(tmp)
        if target.exists():
            _swap(tmp, target)
        else:
            tmp.rename(target)
    except OSError as exc:  # disk full, permissions: bad output location, not a bug
        shutil.rmtree(tmp, ignore_errors=True)
        raise OutputError(f"{target}: cannot write output: {exc.strerror or exc}") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return result


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _swap(new: Path, target: Path) -> None:
    """Replace ``target`` by ``new``; if that fails midway, put the old ``target`` back."""
    old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
    target.rename(old / target.name)
    try:
        new.rename(target)
    except BaseException:
        (old / target.name).rename(target)
        old.rmdir()
        raise
    shutil.rmtree(old, ignore_errors=True)


def check_replaceable(target: Path, force: bool = False) -> None:
    """Raise :class:`OutputError` unless ``target`` is absent, empty, ours, or ``force``."""
    if not target.exists() or force:
        return
    if not target.is_dir():
        raise OutputError(f"{target}: exists and is not a folder; remove it or pick --out")
    if any(target.iterdir()) and not is_seahinf_output(target):
        raise OutputError(
            f"{target}: exists and was not written by seahinf; use --force to replace it"
        )


def is_seahinf_output(folder: Path) -> bool:
    """True when ``folder`` holds a marker, or holds only folders that do.

    The second case is the parent ``--out`` folder of ``synth`` (one folder per spec), so
    that ``compare --out`` can replace it without ``--force``.
    """
    if any((folder / m).exists() for m in MARKERS):
        return True
    entries = list(folder.iterdir())
    return bool(entries) and all(
        entry.is_dir() and any((entry / m).exists() for m in MARKERS) for entry in entries
    )

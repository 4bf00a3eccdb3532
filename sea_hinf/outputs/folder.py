"""Output folders: seahinf replaces what it wrote, never anything else, and atomically.

Ownership. Every folder seahinf writes holds a marker, :data:`MARKER`::

    {"tool": "seahinf", "version": "0.1.0", "kind": "design", "files": ["controller.json", ...]}

A file is seahinf's only when the marker of its folder parses, has this content and lists
the file's name; a sub-folder only when it holds such a marker itself. A file merely named
``report.json`` or ``summary.json`` proves nothing, and folders of seahinf versions that wrote
no marker count as foreign. Writing a folder replaces what is seahinf's there and nothing
else: a file seahinf did not write is never removed or overwritten, with or without
``force``. ``force`` only allows writing into a folder that is not seahinf's (or not empty);
its other files stay where they are, and one in the way of a seahinf file is an error.

Atomicity. A result is filled into a staging folder ``TARGET/.seahinf-*.tmp`` and moved
into place only when complete, under an exclusive lock (``flock``) on ``TARGET``: a failed
or interrupted run leaves the previous result as it was (every move is undone), concurrent
writers of one folder take turns and the last one wins. The staging folder's marker names
the process that made it; one left by a killed process (same host, pid gone) is removed by
the next writer of that folder, one of a live process is left alone.

A kill -9 amid the moves cannot undo them, so every move is first written to the staging
folder's journal (:data:`JOURNAL`); the next writer replays a stale staging folder's journal
backwards before anything else (the previous files go back into place), unless the journal
ends with the commit's last line, and only then removes the staging folder. A staging
folder without a marker (a run killed between creating it and marking it, both under the
lock) is empty and is removed too.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
import socket
import tempfile
from collections.abc import Callable, Collection, Iterator
from pathlib import Path
from typing import TypeVar

from sea_hinf.errors import OutputError
from sea_hinf.outputs.journal import JOURNAL, Journal, do, move, replay, undo
from sea_hinf.version import __version__

MARKER = ".seahinf.json"
KINDS = ("design", "comparison", "sweep", "batch", "schedule", "tune")
TEMPORARY = "temporary"
"""The kind of a staging folder's marker, which also carries ``pid`` and ``host``."""
T = TypeVar("T")


def write_folder_atomically(
    target: Path, fill: Callable[[Path], T], kind: str, force: bool = False
) -> T:
    """Replace seahinf's content of ``target`` by what ``fill(folder)`` writes; return its result.

    ``kind`` (one of :data:`KINDS`) goes into the marker. Files seahinf did not write stay.

    Raises
    ------
    OutputError
        ``target`` is not a folder, is not seahinf's and ``force`` is not set, a file seahinf
        did not write is in the way, or the folder cannot be written.
    """
    target = Path(target)
    check_writable(target, force)
    with _staging(target, kind) as (new, old):
        result = fill(new)
        _commit(target, new, old, kind, merge=False)
    return result


def add_files(folder: Path, files: dict[str, bytes], kind: str, force: bool = False) -> None:
    """Write ``files`` (name: bytes) into ``folder`` atomically, keeping everything else there.

    A file of the same name is replaced only when seahinf wrote it; the marker then lists
    the files seahinf wrote there before and these.

    Raises
    ------
    OutputError
        As :func:`write_folder_atomically`.
    """
    folder = Path(folder)
    check_writable(folder, force, files)
    with _staging(folder, kind) as (new, old):
        for name, data in files.items():
            (new / name).write_bytes(data)
        _commit(folder, new, old, kind, merge=True)


def check_writable(target: Path, force: bool = False, names: Collection[str] = ()) -> None:
    """Raise :class:`OutputError` unless seahinf may write ``target`` (and ``names`` in it).

    Call it before a long computation so that a bad ``--out`` fails at once.
    """
    target = Path(target)
    if not target.exists():
        return
    if not target.is_dir():
        raise OutputError(f"{target}: exists and is not a folder; remove it or pick another --out")
    with _locked(target):  # another writer's staging folder is complete when seen
        _check_entries(target, force, names)


def _check_entries(target: Path, force: bool, names: Collection[str]) -> None:
    if not force and not is_seahinf_output(target):
        raise OutputError(
            f"{target}: exists and was not written by seahinf; use --force to write into it "
            "(nothing seahinf did not write is removed or overwritten)"
        )
    listed = _listed(target)
    for name in (MARKER, *names):
        path = target / name
        if (path.exists() or path.is_symlink()) and not _is_ours(path, listed):
            raise _in_the_way(path)


def is_seahinf_output(folder: Path) -> bool:
    """True when ``folder`` holds a valid marker, or only seahinf's folders (or nothing).

    The second case is the parent ``--out`` folder of ``synth`` (one folder per spec), so
    that ``compare --out`` can write it without ``--force``.
    """
    if read_marker(folder) is not None:
        return True
    return all(_is_temporary(entry) or _is_marked_folder(entry) for entry in folder.iterdir())


def read_marker(folder: Path, kinds: Collection[str] = KINDS) -> dict | None:
    """Return the marker of ``folder`` when it is seahinf's and of one of ``kinds``, else None.

    A marker that is a symbolic link is not one: it could name another folder's files.
    """
    if (folder / MARKER).is_symlink():
        return None
    try:
        marker = json.loads((folder / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(marker, dict) or marker.get("tool") != "seahinf":
        return None
    if marker.get("kind") not in kinds:
        return None
    if marker["kind"] == TEMPORARY:
        return marker if isinstance(marker.get("pid"), int) else None
    files = marker.get("files")
    if not isinstance(files, list) or not all(map(_is_plain_name, files)):
        return None
    return marker


def _write_marker(folder: Path, kind: str, files: list[str]) -> None:
    marker = {"tool": "seahinf", "version": __version__, "kind": kind, "files": files}
    (folder / MARKER).write_text(json.dumps(marker, indent=2) + "\n", encoding="utf-8")


def _is_plain_name(name: object) -> bool:
    return isinstance(name, str) and name not in ("", ".", "..", MARKER) and "/" not in name


def _listed(folder: Path) -> set[str]:
    marker = read_marker(folder)
    return set(marker["files"]) if marker else set()


def _is_marked_folder(path: Path) -> bool:
    return path.is_dir() and not path.is_symlink() and read_marker(path) is not None


def _is_ours(path: Path, listed: set[str]) -> bool:
    """True when seahinf wrote ``path``, an entry of a folder whose marker lists ``listed``."""
    if path.name == MARKER:
        return read_marker(path.parent) is not None
    if path.is_dir() and not path.is_symlink():
        return read_marker(path) is not None
    return path.name in listed


def _is_temporary(path: Path) -> bool:
    return (
        path.name.startswith(".seahinf-")
        and path.name.endswith(".tmp")
        and path.is_dir()
        and read_marker(path, (TEMPORARY,)) is not None
    )


def _is_stale(staging: Path) -> bool:
    """True when the process that made ``staging`` (a temporary folder) is gone."""
    marker = read_marker(staging, (TEMPORARY,)) or {}
    pid = marker.get("pid")
    if marker.get("host") != socket.gethostname() or pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except OSError:  # alive, another user's
        return False
    return False


def _in_the_way(path: Path) -> OutputError:
    return OutputError(
        f"{path}: exists and was not written by seahinf; move it away "
        "(seahinf never removes or overwrites it, not even with --force)"
    )


@contextlib.contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``folder`` (writers of its entries take turns)."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


@contextlib.contextmanager
def _staging(target: Path, kind: str) -> Iterator[tuple[Path, Path]]:
    """Yield ``(new, old)`` folders inside a staging folder in ``target``; remove it after.

    A ``target`` created here gets a marker listing nothing at once, so that a run killed
    before its end leaves a folder the next run recognizes; a failed run removes it again.
    """
    created, stage = False, None
    try:
        try:
            target.mkdir(parents=True)
            created = True
            with _locked(target):
                if not (target / MARKER).exists():
                    _write_marker(target, kind, [])
        except FileExistsError:
            pass
        marker = {"tool": "seahinf", "version": __version__, "kind": TEMPORARY,
                  "pid": os.getpid(), "host": socket.gethostname()}  # fmt: skip
        with _locked(target):  # no writer's check sees the staging folder without its marker
            _recover_stale(target)  # first: a killed run's previous files go back in place
            stage = Path(tempfile.mkdtemp(prefix=".seahinf-", suffix=".tmp", dir=target))
            (stage / MARKER).write_text(json.dumps(marker) + "\n", encoding="utf-8")
        (stage / "new").mkdir()
        (stage / "old").mkdir()
        yield stage / "new", stage / "old"
    except OSError as exc:  # disk full, permissions: bad output location, not a bug
        raise OutputError(f"{target}: cannot write output: {exc.strerror or exc}") from None
    finally:  # an interrupt while the staging folder is made removes it too
        if stage is not None:
            shutil.rmtree(stage, ignore_errors=True)
        if created:
            _remove_if_unused(target)


def _remove_if_unused(target: Path) -> None:
    marker = read_marker(target)
    with contextlib.suppress(OSError):
        if marker and not marker["files"] and [p.name for p in target.iterdir()] == [MARKER]:
            (target / MARKER).unlink()
            target.rmdir()


def _commit(target: Path, new: Path, old: Path, kind: str, merge: bool) -> None:
    """Move seahinf's old content of ``target`` into ``old`` and ``new`` into ``target``.

    ``merge``: replace only the names in ``new`` and keep listing the other files seahinf
    wrote there. Any failure undoes every move.
    """
    _mark_folders(new, kind)
    names = sorted(p.name for p in new.iterdir())
    journal = Journal(new.parent / JOURNAL)
    with _locked(target):
        try:
            if merge:
                marker = read_marker(target)
                kept = [n for n in _listed(target) - set(names) if (target / n).exists()]
                _write_marker(new, marker["kind"] if marker else kind, sorted([*kept, *names]))
            else:
                _write_marker(new, kind, names)
            leftovers: set[Path] = set()
            _evict(target, old, journal, leftovers, set(names) if merge else None, set(names))
            _install(new, target, journal, leftovers)
            journal.close(committed=True)
        except BaseException:
            journal.close(committed=False)
            undo(journal.steps)
            raise


def _mark_folders(folder: Path, kind: str) -> None:
    """Give every sub-folder of ``folder`` that has none a marker listing its entries."""
    for entry in folder.iterdir():
        if entry.is_dir() and not entry.is_symlink():
            _mark_folders(entry, kind)
            if read_marker(entry) is None:
                _write_marker(entry, kind, sorted(p.name for p in entry.iterdir()))


def _evict(
    folder: Path,
    trash: Path,
    journal: Journal,
    leftovers: set[Path],
    only: set[str] | None,
    replacing: Collection[str] = (),
) -> None:
    """Move what seahinf wrote in ``folder`` (only the names in ``only``) into ``trash``.

    What seahinf wrote is what the folder's marker lists, and a seahinf sub-folder the new
    content replaces (``replacing``: e.g. a design folder ``compare`` writes again), or
    every marked sub-folder where the folder has no marker (the parent of ``synth``'s
    folders). In a folder with a marker, a marked sub-folder neither listed nor replaced
    stays (another command's output, or a user's folder holding a copied marker). Stale
    staging folders go too. A seahinf sub-folder holding other files is emptied of
    seahinf's and stays (recorded in ``leftovers``) with those files.
    """
    listed = _listed(folder)
    owned = read_marker(folder) is None  # a bare parent of seahinf folders: all are ours
    for entry in sorted(folder.iterdir()):
        if entry.name == MARKER:
            continue
        if _is_temporary(entry):
            if _is_stale(entry):
                move(entry, trash / entry.name, journal)
        elif _is_abandoned(entry):  # best effort: a finishing writer may be removing it
            with contextlib.suppress(OSError):
                entry.rmdir()
        elif only is not None and entry.name not in only:
            continue
        elif _is_marked_folder(entry):
            if not owned and entry.name not in listed and entry.name not in replacing:
                continue
            do(journal, "mkdir", trash / entry.name)
            _evict(entry, trash / entry.name, journal, leftovers, None)
            if any(entry.iterdir()):
                leftovers.add(entry)
            else:
                do(journal, "rmdir", entry)
        elif entry.name in listed and not entry.is_dir():
            move(entry, trash / entry.name, journal)
    if read_marker(folder) is not None:
        move(folder / MARKER, trash / MARKER, journal)


def _install(new: Path, folder: Path, journal: Journal, leftovers: set[Path]) -> None:
    """Move every entry of ``new`` into ``folder``, the marker first."""
    for entry in sorted(new.iterdir(), key=lambda p: (p.name != MARKER, p.name)):
        place = folder / entry.name
        if not (place.exists() or place.is_symlink()):
            move(entry, place, journal)
        elif place in leftovers and entry.is_dir():
            _install(entry, place, journal, leftovers)
        else:
            raise _in_the_way(place)


def _recover_stale(target: Path) -> None:
    """Replay backwards the journal of every stale staging folder in ``target``
    (:func:`sea_hinf.outputs.journal.replay`): a run killed amid its moves (kill -9) left
    the previous files in its staging folder; they go back where they were, and the
    staging folder itself is then removed by :func:`_evict` as before."""
    for entry in sorted(target.iterdir()):
        if _is_temporary(entry) and _is_stale(entry):
            replay(entry)


def _is_abandoned(path: Path) -> bool:
    """An empty, unmarked staging folder: its run was killed before it could mark it.

    A finishing writer removes its own staging folder outside the lock, so the folder may
    vanish while it is looked at: then it is not abandoned, it is gone.
    """
    if not (path.name.startswith(".seahinf-") and path.name.endswith(".tmp")):
        return False
    try:
        return (
            path.is_dir()
            and not path.is_symlink()
            and read_marker(path, (TEMPORARY,)) is None
            and not any(path.iterdir())
        )
    except OSError:
        return False

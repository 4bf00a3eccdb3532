"""The commented example spec that ``seahinf init`` writes (``sea_hinf/templates/spec.yaml``)."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from sea_hinf.errors import OutputError


def spec_template() -> str:
    """Return the example spec: the paper's actuator, every field commented."""
    return (resources.files("sea_hinf") / "templates" / "spec.yaml").read_text(encoding="utf-8")


def write_spec_template(path: Path, force: bool = False) -> Path:
    """Write :func:`spec_template` to ``path``, atomically; return the path.

    Raises
    ------
    OutputError
        ``path`` exists (and ``force`` is not set), is a folder, or cannot be written.
    """
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{path}: is a folder; give a file name such as {path / 'spec.yaml'}")
    if path.exists() and not force:
        raise OutputError(f"{path}: exists; use --force to overwrite it")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        try:
            tmp.write_text(spec_template(), encoding="utf-8")
            tmp.replace(path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
    except OSError as exc:
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    return path

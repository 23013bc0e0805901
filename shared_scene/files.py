"""Safe output: every file is written under a temporary name and renamed into place, and an existing file is
replaced only when the caller says so, so a failed or refused write never damages what is already there."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

from .errors import ClaybenchError


def refuse_existing(paths: Iterable[Path], overwrite: bool) -> None:
    """Raise :class:`ClaybenchError` naming the files that exist, unless ``overwrite``."""
    if overwrite:
        return
    existing = [str(p) for p in paths if Path(p).exists()]
    if existing:
        raise ClaybenchError(f"{', '.join(existing)}: already exists (pass --overwrite to replace)")


def atomic_write(target: Path, write: Callable[[Path], None]) -> None:
    """Call ``write(tmp)`` on a temporary file beside ``target``, then rename it to ``target``. The file gets the
    permissions a plain ``open`` would give it (0666 less the umask), not the temporary file's 0600."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def document(fmt: str, fields: dict) -> dict:
    """``{"format": fmt, "version": 1, **fields}``: a JSON document beside outputs."""
    return {"format": fmt, "version": 1, **fields}


def write_document(path: Path, fmt: str, fields: dict) -> None:
    """Write :func:`document` as indented JSON, atomically."""
    text = json.dumps(document(fmt, fields), indent=1) + "\n"
    atomic_write(path, lambda tmp: tmp.write_text(text))


def read_document(path: Path, fmt: str, producer: str) -> dict:
    """The JSON document :func:`write_document` wrote at ``path``; a missing file, bad JSON or another format is a
    :class:`ClaybenchError` naming the file (and ``producer``, the command that writes such folders)."""
    path = Path(path)
    if not path.is_file():
        raise ClaybenchError(f"{path}: no such file; is {path.parent} the output of `{producer}`?")
    try:
        found = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ClaybenchError(f"{path}: not JSON ({exc.msg}, line {exc.lineno})") from None
    if not isinstance(found, dict) or found.get("format") != fmt:
        raise ClaybenchError(f"{path}: format: not a {fmt} document")
    return found

"""Safe output: every file is written under a temporary name and renamed into place, and an existing file is
replaced only when the caller says so, so a failed or refused write never damages what is already there."""

from __future__ import annotations

import json
import os
import sys
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

from .errors import ClaybenchError, Issue, SceneError


def check_targets(paths: Iterable[Path], overwrite: bool) -> None:
    """Before any work: raise :class:`ClaybenchError` naming the first output that could not be written (its folder
    is a file, or cannot be created or written; the target is a folder) and, unless ``overwrite``, the outputs that
    already exist."""
    paths = [Path(p) for p in paths]
    for p in paths:
        if "\0" in str(p):
            raise ClaybenchError(f"{str(p)!r}: a path may not contain a NUL byte")
    for folder in dict.fromkeys(p.parent for p in paths):
        _check_folder(folder)
    for p in paths:
        if p.is_dir():
            raise ClaybenchError(f"{p}: is a folder, not a file claybench can write")
    existing = [str(p) for p in paths if p.exists()]
    if existing and not overwrite:
        raise ClaybenchError(f"{', '.join(existing)}: already exists (pass --overwrite to replace)")


def _check_folder(folder: Path) -> None:
    """``folder`` exists as a writable folder, or its nearest existing ancestor is one (so it can be created)."""
    existing = folder
    while not existing.exists():
        if existing.is_symlink() or existing.parent == existing:
            break
        existing = existing.parent
    if not existing.is_dir():
        raise ClaybenchError(f"{existing}: not a folder, so {folder} cannot hold the outputs")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ClaybenchError(f"{existing}: not writable, so {folder} cannot hold the outputs")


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


class _DuplicateKey(ValueError):
    pass


def _unique_pairs(pairs: list) -> dict:
    out = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKey(key)
        out[key] = value
    return out


class OversizedInteger:
    """A JSON integer beyond Python's digit limit, kept as its digit count so that the validation that meets it
    names its field (no field of the format takes an object)."""

    def __init__(self, digits: int):
        self.digits = digits

    def __repr__(self) -> str:
        return f"<an integer of {self.digits} digits>"


def _bounded_int(digits: str):
    """``int(digits)``, or an :class:`OversizedInteger` beyond Python's digit limit."""
    limit, count = sys.get_int_max_str_digits(), len(digits.lstrip("-"))
    return OversizedInteger(count) if limit and count > limit else int(digits)


def parse_json(text: str, file: str, oversized: bool = False):
    """The JSON value of ``text``; a :class:`SceneError` naming ``file`` for malformed JSON, a duplicate key in any
    object (which plain ``json.loads`` would silently resolve to the last one), nesting deeper than Python's
    recursion limit, or a number beyond its digit limit; with ``oversized``, such an integer is read as an
    :class:`OversizedInteger` instead, for the validation to refuse at its field."""
    try:
        return json.loads(text, object_pairs_hook=_unique_pairs, parse_int=_bounded_int if oversized else None)
    except _DuplicateKey as exc:
        raise SceneError(file, [Issue("", f"duplicate key {exc.args[0]!r} in one JSON object")]) from None
    except json.JSONDecodeError as exc:
        where = f"line {exc.lineno}, column {exc.colno}"
        raise SceneError(file, [Issue("", f"malformed JSON at {where}: {exc.msg}")]) from None
    except RecursionError:
        raise SceneError(file, [Issue("", "JSON nested too deeply")]) from None
    except ValueError as exc:  # e.g. an integer beyond Python's digit limit
        raise SceneError(file, [Issue("", f"unreadable JSON value: {exc}")]) from None


def read_document(path: Path, fmt: str, producer: str) -> dict:
    """The JSON document :func:`write_document` wrote at ``path``; a missing file, bad JSON or another format is a
    :class:`ClaybenchError` naming the file (and ``producer``, the command that writes such folders)."""
    path = Path(path)
    if not path.is_file():
        raise ClaybenchError(f"{path}: no such file; is {path.parent} the output of `{producer}`?")
    found = parse_json(path.read_text(), str(path))
    if not isinstance(found, dict) or found.get("format") != fmt:
        raise ClaybenchError(f"{path}: format: not a {fmt} document")
    return found

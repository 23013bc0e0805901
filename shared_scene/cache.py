"""Where claybench keeps what it can rebuild: ``$CLAYBENCH_CACHE`` (default ``~/.cache/claybench``), one folder
per kind of entry (:data:`KINDS`). Deleting any of it only costs the time to rebuild it."""

from __future__ import annotations

import os
from pathlib import Path

KINDS = ("meshes", "references")  # ground-truth meshes (PLY), reference sets (what `claybench gt` writes)
KEY_DIGITS = 24  # hex digits of SHA-256 kept in every key (settings, cache entries, trials) and identity


def cache_root() -> Path:
    return Path(os.environ.get("CLAYBENCH_CACHE", Path.home() / ".cache" / "claybench"))


def cache_folder(kind: str) -> Path:
    """The folder of one kind of cached entry (:data:`KINDS`)."""
    if kind not in KINDS:
        raise ValueError(f"cache kind: {kind!r} is not one of {', '.join(KINDS)}")
    return cache_root() / kind

"""Settings records: one frozen dataclass per stage, whose :meth:`Settings.key` is also its cache key.

A stage is called with its settings object and nothing else that changes its output, so the object that steers a
render is the object that names its cached result, and the two cannot disagree. The key is the SHA-256 of the
record's class name and its fields as canonical JSON (sorted keys), so any change of any field changes it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import Self


@dataclasses.dataclass(frozen=True)
class Settings:
    """Base of the stage settings (``FrameSettings``, ``ReferenceSettings``, ``ScoreSettings``)."""

    def as_dict(self) -> dict:
        """The fields as plain JSON values (tuples become lists)."""
        return json.loads(json.dumps(dataclasses.asdict(self)))

    def key(self) -> str:
        """24 hex digits of SHA-256 over the class name and :meth:`as_dict` (module docstring)."""
        text = json.dumps({"settings": type(self).__name__, **self.as_dict()}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:24]

    def replace(self, **changes) -> Self:
        """A copy with ``changes`` applied (and validated again)."""
        return dataclasses.replace(self, **changes)

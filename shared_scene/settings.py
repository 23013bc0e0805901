"""Settings records: one frozen dataclass per stage, whose :meth:`Settings.key` is also its cache key.

A stage is called with its settings object and nothing else that changes its output, so the object that steers a
render is the object that names its cached result, and the two cannot disagree. The key is the SHA-256 of the
record's class name and its fields as canonical JSON (sorted keys), so any change of any field changes it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import typing
from typing import Self

from .cache import KEY_DIGITS
from .errors import ClaybenchError
from .files import read_document, write_document

TRUE, FALSE = ("true", "yes", "on", "1"), ("false", "no", "off", "0")
AO_DISTANCE = 0.5  # metres an ambient-occlusion ray reaches by default, in the frame and in the reference alike


@dataclasses.dataclass(frozen=True)
class Settings:
    """Base of the stage settings (``FrameSettings``, ``ReferenceSettings``, ``ScoreSettings``)."""

    def as_dict(self) -> dict:
        """The fields as plain JSON values (tuples become lists)."""
        return json.loads(json.dumps(dataclasses.asdict(self)))

    def key(self) -> str:
        """SHA-256 over the class name and :meth:`as_dict` (module docstring), its first
        :data:`~shared_scene.cache.KEY_DIGITS` hex digits."""
        text = json.dumps({"settings": type(self).__name__, **self.as_dict()}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:KEY_DIGITS]

    def replace(self, **changes) -> Self:
        """A copy with ``changes`` applied (and validated again)."""
        return dataclasses.replace(self, **changes)

    def assigned(self, assignments: list[str], option: str = "--set") -> Self:
        """A copy with each ``NAME=VALUE`` of ``assignments`` applied, VALUE read as the field's type (a bool as
        true/false, yes/no, on/off or 1/0); a :class:`ClaybenchError` naming ``option`` and the field otherwise."""
        types = typing.get_type_hints(type(self))
        changes = {}
        for text in assignments:
            name, eq, value = text.partition("=")
            name = name.strip()
            if not eq or name not in types:
                known = ", ".join(f.name for f in dataclasses.fields(self))
                raise ClaybenchError(f"{option} {text!r}: not NAME=VALUE with NAME one of {known}")
            changes[name] = _typed(types[name], value.strip(), f"{option} {name}")
        return self.replace(**changes)

    def write(self, path, extra: dict | None = None) -> None:
        """A settings file (``"format": "claybench-settings"``, the class name and every field, and ``extra``
        fields beside them) that :meth:`read` takes back; written atomically."""
        write_document(
            path, SETTINGS_FORMAT, {"kind": type(self).__name__, "settings": self.as_dict(), **(extra or {})}
        )

    @classmethod
    def read(cls, path) -> Self:
        """The settings of a file :meth:`write` wrote; fields it does not give keep their defaults. A
        :class:`ClaybenchError` names the file and the field that is wrong."""
        doc = read_document(path, SETTINGS_FORMAT, "claybench tune (recommended.json) or Settings.write")
        fields = doc.get("settings")
        if doc.get("kind") != cls.__name__ or not isinstance(fields, dict):
            raise ClaybenchError(f"{path}: kind: holds {doc.get('kind')!r} settings, not {cls.__name__}")
        types = typing.get_type_hints(cls)
        for name, value in fields.items():
            if name not in types:
                raise ClaybenchError(f"{path}: settings.{name}: not a {cls.__name__} field")
            kind = types[name]
            if kind in (bool, int, float, str) and not (
                isinstance(value, kind) or (kind is float and isinstance(value, int) and not isinstance(value, bool))
            ):
                raise ClaybenchError(f"{path}: settings.{name}: {value!r} is not a {kind.__name__}")
        try:
            return cls(**fields)
        except ClaybenchError as exc:
            raise ClaybenchError(f"{path}: {exc}") from None


SETTINGS_FORMAT = "claybench-settings"


def _typed(kind, value: str, where: str):
    """``value`` read as ``kind`` (bool, int, float or str)."""
    try:
        if kind is bool:
            if value.lower() not in TRUE + FALSE:
                raise ValueError(value)
            return value.lower() in TRUE
        return kind(value)
    except (TypeError, ValueError):
        raise ClaybenchError(f"{where}: {value!r} is not a {getattr(kind, '__name__', kind)}") from None

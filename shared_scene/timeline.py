"""The scene format's keyframes: a camera's path and an edit's track, each a timeline of keys, and how a value is
read between them (:mod:`shared_scene.keyframes` has the formulas).

A timeline holds 1 to :data:`MAX_KEYS` keys at strictly increasing times; a value is constant before the first key
and after the last. Fields a key leaves out are left out of its document too.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated

from pydantic import Field, model_validator

from .keyframes import hermite, slerp_keys
from .primitives import NonNegative, Positive, Quaternion, Record, Vec3

MAX_KEYS = 1024  # keys of one camera path or edit track
FieldOfView = Annotated[float, Field(gt=0, lt=180)]


def is_unset(value) -> bool:
    """Whether an optional field holds nothing (it is then left out of the document)."""
    return value is None


def _check_timeline(keys: Sequence) -> None:
    """At least one key, and key times strictly increasing (a ValueError naming the key)."""
    if not keys:
        raise ValueError("keys: must have at least one key")
    for i in range(1, len(keys)):
        if not keys[i].time > keys[i - 1].time:
            raise ValueError(
                f"keys[{i}].time: {keys[i].time:g} s does not follow keys[{i - 1}].time = {keys[i - 1].time:g} s "
                "(times must increase strictly)"
            )


ANIMATED_PROPERTIES = ("translation", "rotation", "scale", "blend")


class EditKey(Record):
    """An edit's keyed properties at ``time`` seconds: any of ``translation``, ``rotation`` (quaternion w, x, y, z),
    ``scale`` and ``blend``."""

    time: float
    translation: Vec3 | None = Field(None, exclude_if=is_unset)
    rotation: Quaternion | None = Field(None, exclude_if=is_unset)
    scale: Positive | None = Field(None, exclude_if=is_unset)
    blend: NonNegative | None = Field(None, exclude_if=is_unset)

    @model_validator(mode="after")
    def _keys_a_property(self):
        if not self.properties():
            raise ValueError(f"names none of {', '.join(ANIMATED_PROPERTIES)}")
        return self

    def properties(self) -> tuple[str, ...]:
        """The properties this key names, in :data:`ANIMATED_PROPERTIES` order."""
        return tuple(name for name in ANIMATED_PROPERTIES if getattr(self, name) is not None)


class EditTrack(Record):
    """Keyframes of edit number ``edit`` of the model. Between keys, translation follows the Catmull-Rom Hermite
    spline, scale and blend the monotone one (so they stay within their keys, hence valid), rotation piecewise
    slerp (:mod:`shared_scene.keyframes`); constant before the first key and after the last. Every key names the
    same properties; a property the track does not key keeps the edit's own value."""

    edit: Annotated[int, Field(ge=0)]
    keys: Annotated[tuple[EditKey, ...], Field(max_length=MAX_KEYS)]

    @model_validator(mode="after")
    def _check(self):
        _check_timeline(self.keys)
        named = self.keys[0].properties()
        for i, key in enumerate(self.keys):
            if key.properties() != named:
                raise ValueError(
                    f"keys[{i}]: keys {', '.join(key.properties())}, but keys[0] keys {', '.join(named)} "
                    "(every key of a track names the same properties)"
                )
        return self

    def values_at(self, t: float) -> dict:
        """The keyed properties at ``t`` seconds: property name → value."""
        times = [key.time for key in self.keys]
        out = {}
        for name in self.keys[0].properties():
            values = [getattr(key, name) for key in self.keys]
            if name == "rotation":
                value = slerp_keys(times, values, t)
            else:
                value = hermite(times, values, t, monotone=name != "translation")
            out[name] = tuple(float(c) for c in value) if value.ndim else float(value)
        return out


class CameraKey(Record):
    """The camera's ``position`` and ``target`` at ``time`` seconds, and its ``fov_y`` (default: the camera's)."""

    time: float
    position: Vec3
    target: Vec3
    fov_y: FieldOfView | None = Field(None, exclude_if=is_unset)


class CameraPath(Record):
    """Keyframes of the camera: position and target follow the Catmull-Rom Hermite spline, fov_y the monotone one
    (so it stays within its keys), constant before the first key and after the last (:mod:`shared_scene.keyframes`)."""

    keys: Annotated[tuple[CameraKey, ...], Field(max_length=MAX_KEYS)]

    @model_validator(mode="after")
    def _times(self):
        _check_timeline(self.keys)
        return self

    def at(self, t: float, fov_y: float) -> tuple[Vec3, Vec3, float]:
        """(position, target, fov_y) at ``t`` seconds; ``fov_y`` stands in for the keys that give none."""
        times = [key.time for key in self.keys]
        position = hermite(times, [key.position for key in self.keys], t)
        target = hermite(times, [key.target for key in self.keys], t)
        fov = hermite(times, [fov_y if key.fov_y is None else key.fov_y for key in self.keys], t, monotone=True)
        return tuple(float(c) for c in position), tuple(float(c) for c in target), float(fov)

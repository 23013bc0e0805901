"""The scene format: models (edit lists), instances, camera, lights, environment and fog.

Conventions: right-handed, y up, metres; colours are linear sRGB; radiometric quantities use Mitsuba's units
(sun irradiance in W/m², spot and point intensity in W/sr, environment radiance in W/(m² sr)). Every record
is immutable and rejects unknown keys, NaN and infinity.

Time: a camera may follow a keyframed ``path``, a model's edits may be keyframed (``animation``; both timelines in
:mod:`shared_scene.timeline`), an instance may move (``motion``); ``Scene.at(t)`` is the static scene at instant t.
Fields that a static scene leaves out are left out of its document too, so a static scene serialises as it did
before they existed.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator

from .bounds import edit_boxes
from .errors import ClaybenchError, from_validation_error
from .lights import AnyLight, ConstantEnvironment, Environment
from .motion import instance_pose, matrix_quaternion
from .primitives import (
    Direction,
    Edit,
    NonNegative,
    Positive,
    Quaternion,
    Record,
    RelativePath,
    Vec3,
    relative_path,
)
from .splat_style import LooseStyle
from .timeline import CameraPath, EditTrack, FieldOfView, is_unset

FORMAT_NAME = "claybench-scene"
FORMAT_VERSION = 1

MAX_EDITS_PER_MODEL = 262_144
MAX_MODEL_RESOLUTION = 2048  # voxels along the longest axis of a model's bounds
MAX_MODEL_VOXELS = 2**32  # voxel grid cells of one model's extent
MAX_GRID_SIDE = 2**20  # nodes along a side of the evaluator's grid over Model.bounds (UInt32 cell arithmetic)
MAX_IMAGE_SIDE = 8192
MAX_INSTANCES = 65_536

Name = Annotated[str, Field(min_length=1, max_length=128, pattern=r"^[A-Za-z0-9_.\-]+$")]


def _empty(value) -> bool:
    return not value


def _issue(exc: ValidationError) -> str:
    """The first issue of a record's validation error, as ``path: message``."""
    issue = from_validation_error("", exc).issues[0]
    return f"{issue.path}: {issue.message}" if issue.path else issue.message


class Model(Record):
    """An ordered edit list, inline (``edits``) or in a ``.npz`` sidecar (``edits_file``), plus its sampling.

    Exactly one of ``voxel_size`` (metres) and ``resolution`` (voxels along the longest side of the bounds).
    After loading, ``edits`` always holds the list; ``edits_file`` records where it is saved. ``animation`` keys
    some edits over time (at most one :class:`EditTrack` per edit); it lives in the scene file, never in the
    sidecar, which holds the edits as they are without it.
    """

    name: Name
    edits: tuple[Edit, ...] = ()
    edits_file: RelativePath | None = None
    voxel_size: Positive | None = None
    resolution: Annotated[int, Field(ge=8, le=MAX_MODEL_RESOLUTION)] | None = None
    animation: tuple[EditTrack, ...] = Field((), exclude_if=_empty)
    style: LooseStyle | None = Field(None, exclude_if=is_unset)  # None: tight (shared_scene.splat_style)

    @field_validator("edits_file")
    @classmethod
    def _sidecar_path(cls, v):
        if v is None:
            return v
        if not v.endswith(".npz"):
            raise ValueError("must name a .npz file")
        return relative_path(v)

    @field_validator("edits")
    @classmethod
    def _edit_count(cls, v):
        if len(v) > MAX_EDITS_PER_MODEL:
            raise ValueError(f"{len(v)} edits: at most {MAX_EDITS_PER_MODEL} per model")
        return v

    @model_validator(mode="after")
    def _check(self):
        if (self.voxel_size is None) == (self.resolution is None):
            raise ValueError("voxel_size: give exactly one of voxel_size and resolution")
        if not self.edits:
            raise ValueError("edits: the model has no edits")
        if not any(e.op == "add" for e in self.edits):
            raise ValueError("edits: the model has no 'add' edit, so its surface is empty")
        side = self.sampled_resolution()
        if side > MAX_MODEL_RESOLUTION + 1e-9:
            raise ValueError(f"voxel_size: {side:.0f} voxels along the longest side, at most {MAX_MODEL_RESOLUTION}")
        lo, hi = self.extent()
        voxels = int(np.prod(np.ceil((hi - lo) / self.voxel_pitch()), dtype=np.int64))
        if voxels > MAX_MODEL_VOXELS:
            raise ValueError(f"voxel_size: {voxels} voxels, at most {MAX_MODEL_VOXELS}")
        if not np.all(np.isfinite(np.subtract(*reversed(self.bounds())))):
            raise ValueError(
                "edits: the box that holds the surface overflows (a soft blend far larger than the shapes it joins)"
            )
        if max(self.grid_dims()) > MAX_GRID_SIDE:
            raise ValueError(
                f"edits: the box that holds the surface is {max(self.grid_dims())} voxels wide, at most "
                f"{MAX_GRID_SIDE} (soft blends far larger than the shapes they join push it out)"
            )
        return self

    @model_validator(mode="after")
    def _tracks(self):
        first: dict[int, int] = {}
        for i, track in enumerate(self.animation):
            if track.edit >= len(self.edits):
                raise ValueError(f"animation[{i}].edit: no edit {track.edit}: the model has {len(self.edits)} edits")
            if track.edit in first:
                raise ValueError(
                    f"animation[{i}].edit: edit {track.edit} already has a track (animation[{first[track.edit]}])"
                )
            first[track.edit] = i
        return self

    @property
    def animated(self) -> bool:
        return bool(self.animation)

    def at(self, t: float) -> Model:
        """The model at ``t`` seconds: each animated edit's properties replaced by its track's values there, no
        animation, and voxels of this model's pitch (``voxel_size = self.voxel_pitch()``), so they keep their size
        from frame to frame; validated like the file (a :class:`ClaybenchError` naming the model and t). Itself
        when it is not animated. Only the animated edits are built anew, and the boxes of the others are reused."""
        if not self.animation:
            return self
        edits = list(self.edits)
        for i, track in enumerate(self.animation):
            edit = self.edits[track.edit]
            try:
                edits[track.edit] = type(edit).model_validate({**dict(edit), **track.values_at(t)})
            except ValidationError as exc:
                raise ClaybenchError(f"model {self.name!r} at t = {t:g} s: animation[{i}]: {_issue(exc)}") from None
        edits = tuple(edits)
        edit_boxes(edits, self.edits, [track.edit for track in self.animation])
        snapshot = self.model_copy(
            update={"edits": edits, "animation": (), "voxel_size": self.voxel_pitch(), "resolution": None}
        )
        try:
            return snapshot._check()
        except ValueError as exc:
            raise ClaybenchError(f"model {self.name!r} at t = {t:g} s: {exc}") from None

    def at_resolution(self, resolution: int) -> Model:
        """This model sampled at ``resolution`` voxels along its extent's longest side, validated like the file (a
        :class:`ClaybenchError` naming the limit it breaks)."""
        try:
            return Model.model_validate({**dict(self), "voxel_size": None, "resolution": resolution})
        except ValidationError as exc:
            raise ClaybenchError(f"resolution {resolution}: model {self.name!r}: {_issue(exc)}") from None

    def extent(self) -> tuple[np.ndarray, np.ndarray]:
        """The sculpture's nominal box, which sizes its voxels (``resolution`` of them along its longest side) and
        frames it: the adds' boxes, each grown by blend / 4. It need not hold the whole surface (:meth:`bounds`
        does)."""
        lo, hi = edit_boxes(self.edits).extent
        return lo.copy(), hi.copy()

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """A box that provably contains the surface: the hull of the adds' boxes grown by
        :func:`shared_scene.bounds.surface_margins`."""
        lo, hi = edit_boxes(self.edits).bounds
        return lo.copy(), hi.copy()

    def voxel_pitch(self) -> float:
        """Voxel edge length in metres: ``voxel_size``, or the longest side of :meth:`extent` / ``resolution``."""
        if self.voxel_size is not None:
            return float(self.voxel_size)
        lo, hi = self.extent()
        return float(np.max(hi - lo)) / self.resolution

    def sampled_resolution(self) -> float:
        """Voxels along the longest side of :meth:`extent` at :meth:`voxel_pitch` (``resolution``, or, with
        ``voxel_size``, a number that need not be whole)."""
        lo, hi = self.extent()
        return float(np.max(hi - lo)) / self.voxel_pitch()

    def grid_dims(self) -> tuple[int, int, int]:
        """Voxels per axis covering :meth:`bounds` at :meth:`voxel_pitch`."""
        lo, hi = self.bounds()
        pitch = self.voxel_pitch()
        return tuple(max(1, math.ceil(float(x) / pitch - 1e-9)) for x in hi - lo)


class Motion(Record):
    """Rigid motion per second: ``linear`` velocity (m/s) and ``angular`` velocity (axis · rad/s, world frame) about
    the instance's origin (:func:`shared_scene.motion.instance_pose`)."""

    linear: Vec3 = (0.0, 0.0, 0.0)
    angular: Vec3 = (0.0, 0.0, 0.0)


class Instance(Record):
    """A placed model: ``x_world = translation + scale · R(rotation) · x_model``."""

    model: Name
    translation: Vec3 = (0.0, 0.0, 0.0)
    rotation: Quaternion = (1.0, 0.0, 0.0, 0.0)
    scale: Positive = 1.0
    motion: Motion | None = None

    def at(self, t: float) -> Instance:
        """The instance posed at ``t`` seconds (:func:`shared_scene.motion.instance_pose`) without motion; itself
        when it does not move."""
        if self.motion is None:
            return self
        pose = instance_pose(self, t)
        translation = tuple(float(c) for c in pose.translation)
        placed = {"translation": translation, "rotation": matrix_quaternion(pose.rotation), "motion": None}
        try:
            return Instance.model_validate({**dict(self), **placed})
        except ValidationError as exc:
            raise ClaybenchError(f"instance of {self.model!r} at t = {t:g} s: {_issue(exc)}") from None


def _view_problem(position, target, up) -> str | None:
    """Why a camera at ``position`` looking at ``target`` with ``up`` has no view frame (``field: reason``), or
    None."""
    with np.errstate(over="ignore"):
        forward = np.subtract(target, position)
    if not np.isfinite(forward).all() or np.abs(forward).max() > 1e150:
        return "target: too far from position (target - position overflows when normalised)"
    if np.linalg.norm(forward) < 1e-9:
        return "target: must differ from position"
    if np.linalg.norm(np.cross(forward, up)) < 1e-9 * np.linalg.norm(forward) * max(np.linalg.norm(up), 1e-30):
        return "up: must not be parallel to the viewing direction"
    return None


class Camera(Record):
    """Pinhole or thin-lens camera looking from ``position`` at ``target``; ``fov_y`` is vertical, in degrees. With a
    ``path``, :meth:`at` takes position, target and fov_y from it; each of its keys must give a view with ``up``."""

    type: Literal["pinhole", "thin_lens"] = "pinhole"
    position: Vec3 = (0.0, 1.0, 4.0)
    target: Vec3 = (0.0, 0.5, 0.0)
    up: Direction = (0.0, 1.0, 0.0)
    fov_y: FieldOfView = 40.0
    resolution: tuple[
        Annotated[int, Field(ge=1, le=MAX_IMAGE_SIDE)], Annotated[int, Field(ge=1, le=MAX_IMAGE_SIDE)]
    ] = (640, 360)
    aperture_radius: NonNegative = 0.0
    focus_distance: Positive | None = None
    near_clip: Positive = 1e-2
    far_clip: Positive = 1e4
    path: CameraPath | None = Field(None, exclude_if=is_unset)

    @model_validator(mode="after")
    def _check(self):
        problem = _view_problem(self.position, self.target, self.up)
        if problem:
            raise ValueError(problem)
        for i, key in enumerate(self.path.keys if self.path else ()):
            problem = _view_problem(key.position, key.target, self.up)
            if problem:
                raise ValueError(f"path.keys[{i}]: {problem}")
        if self.type == "thin_lens" and (self.aperture_radius <= 0 or self.focus_distance is None):
            raise ValueError("aperture_radius: a thin_lens camera needs aperture_radius > 0 and focus_distance")
        if self.type == "pinhole" and self.aperture_radius > 0:
            raise ValueError("aperture_radius: a pinhole camera has no aperture; use type 'thin_lens'")
        if self.near_clip >= self.far_clip:
            raise ValueError("near_clip: must be < far_clip")
        return self

    def scaled(self, factor: float) -> Camera:
        """The same view at ``factor`` × the resolution (each side rounded, at least 1 pixel), validated like the
        file: a :class:`ValueError` names the resolution a factor would give when it is out of range."""
        w, h = (max(1, round(side * factor)) for side in self.resolution)
        if max(w, h) > MAX_IMAGE_SIDE:
            raise ValueError(f"scale {factor:g}: a {w}x{h} image, at most {MAX_IMAGE_SIDE} pixels a side")
        return self.model_copy(update={"resolution": (w, h)})

    def at(self, t: float) -> Camera:
        """The camera at ``t`` seconds without a path: position, target and fov_y from :meth:`CameraPath.at`,
        validated like the file (a :class:`ClaybenchError` naming ``camera.path`` and t where the view degenerates,
        target on position or the view along up); itself when it has no path."""
        if self.path is None:
            return self
        position, target, fov_y = self.path.at(t, self.fov_y)
        try:
            return Camera.model_validate(
                {**dict(self), "position": position, "target": target, "fov_y": fov_y, "path": None}
            )
        except ValidationError as exc:
            raise ClaybenchError(f"camera.path: at t = {t:g} s: {_issue(exc)}") from None


class Box(Record):
    min: Vec3
    max: Vec3

    @model_validator(mode="after")
    def _ordered(self):
        if any(a >= b for a, b in zip(self.min, self.max, strict=True)):
            raise ValueError("max: every component must be greater than min")
        return self


class Fog(Record):
    """Homogeneous medium: scattering and absorption coefficients (1/m), Henyey–Greenstein ``g``, optional box."""

    sigma_s: NonNegative = 0.02
    sigma_a: NonNegative = 0.005
    g: Annotated[float, Field(gt=-1, lt=1)] = 0.0
    bounds: Box | None = None


class Scene(Record):
    format: Literal["claybench-scene"] = FORMAT_NAME
    version: Literal[1] = FORMAT_VERSION
    models: tuple[Model, ...]
    instances: tuple[Instance, ...]
    camera: Camera = Camera()
    lights: tuple[AnyLight, ...] = ()
    environment: Environment = ConstantEnvironment()
    fog: Fog | None = None

    @field_validator("models")
    @classmethod
    def _models(cls, v):
        if not v:
            raise ValueError("the scene has no models")
        names = [m.name for m in v]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"duplicate model name(s): {', '.join(dup)}")
        return v

    @field_validator("instances")
    @classmethod
    def _instances(cls, v):
        if not v:
            raise ValueError("the scene has no instances")
        if len(v) > MAX_INSTANCES:
            raise ValueError(f"{len(v)} instances: at most {MAX_INSTANCES}")
        return v

    @model_validator(mode="after")
    def _references(self):
        names = {m.name for m in self.models}
        for i, inst in enumerate(self.instances):
            if inst.model not in names:
                raise ValueError(f"instances[{i}].model: unknown model {inst.model!r}")
        return self

    def model(self, name: str) -> Model:
        for m in self.models:
            if m.name == name:
                return m
        raise KeyError(name)

    def edit_count(self) -> int:
        return sum(len(m.edits) for m in self.models)

    @property
    def animated(self) -> bool:
        """Whether anything changes over time: a camera path, an animated model or a moving instance."""
        return (
            self.camera.path is not None
            or any(m.animated for m in self.models)
            or any(i.motion is not None for i in self.instances)
        )

    def at(self, t: float) -> Scene:
        """The static scene at ``t`` seconds: the camera (:meth:`Camera.at`), each model (:meth:`Model.at`) and each
        instance (:meth:`Instance.at`) at t. What does not change is kept as the same object (a static model keeps
        its identity and caches); a static scene is returned itself."""
        if not self.animated:
            return self
        return self.model_copy(
            update={
                "camera": self.camera.at(t),
                "models": tuple(m.at(t) for m in self.models),
                "instances": tuple(i.at(t) for i in self.instances),
            }
        )

    def scaled(self, factor: float) -> Scene:
        """The same scene seen at ``factor`` × the camera's resolution (:meth:`Camera.scaled`); a
        :class:`ClaybenchError` when that resolution is out of range."""
        try:
            return self.model_copy(update={"camera": self.camera.scaled(factor)})
        except ValueError as exc:
            raise ClaybenchError(f"camera.resolution: {exc}") from None

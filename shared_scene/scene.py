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
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator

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
    world_bounds,
)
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
        _boxes(edits, self.edits, [track.edit for track in self.animation])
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
        lo, hi = _boxes(self.edits).extent
        return lo.copy(), hi.copy()

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """A box that provably contains the surface: the hull of the adds' boxes grown by :func:`surface_margins`."""
        lo, hi = _boxes(self.edits).bounds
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


_BOX_MEMO: dict[int, tuple] = {}  # id(edits) → (edits, boxes); holding the tuple keeps its id from being reused
_BOX_MEMO_SIZE = 16


@dataclass(frozen=True)
class _Boxes:
    """An edit tuple's :meth:`Model.extent` and :meth:`Model.bounds`, and its adds' world boxes."""

    extent: tuple[np.ndarray, np.ndarray]
    bounds: tuple[np.ndarray, np.ndarray]
    adds: np.ndarray  # (N,) positions of the adds in the edit tuple
    lo: np.ndarray  # (N, 3) their world boxes
    hi: np.ndarray


def _boxes(edits: tuple, base: tuple | None = None, changed: Sequence[int] = ()) -> _Boxes:
    """The :class:`_Boxes` of an edit tuple, memoised by identity, least recently used out (edits are immutable;
    large models ask for their boxes at every evaluation). ``base``: an edit tuple with the same operations that
    differs from ``edits`` only at the positions ``changed`` (an animated snapshot's edits and the model's), whose
    adds' world boxes are reused for the unchanged ones."""
    entry = _BOX_MEMO.pop(id(edits), None)
    if entry is not None and entry[0] is edits:
        _BOX_MEMO[id(edits)] = entry
        return entry[1]
    positions = np.flatnonzero([e.op == "add" for e in edits])
    adds = [edits[i] for i in positions]
    if base is None:
        lo, hi = world_bounds(adds)
    else:
        known = _boxes(base)
        lo, hi = known.lo.copy(), known.hi.copy()
        rows = np.flatnonzero(np.isin(positions, changed))
        if len(rows):
            lo[rows], hi[rows] = world_bounds([adds[r] for r in rows])
    pad = np.array([e.blend for e in adds])[:, None] / 4.0
    extent = ((lo - pad).min(axis=0), (hi + pad).max(axis=0))
    margins = surface_margins(adds, lo, hi)
    boxes = _Boxes(extent, (lo.min(axis=0) - margins[0], hi.max(axis=0) + margins[1]), positions, lo, hi)
    if len(_BOX_MEMO) >= _BOX_MEMO_SIZE:
        _BOX_MEMO.pop(next(iter(_BOX_MEMO)))
    _BOX_MEMO[id(edits)] = (edits, boxes)
    return boxes


SMIN_DROP, SMIN_REACH = 0.25, 1.25  # smin lowers by at most r/4; an add at distance > R + 5r/4 cannot pull below R


def surface_margins(adds, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(2, 3) margins, ``[0]`` below and ``[1]`` above the hull [min lo, max hi] of the adds' boxes (lo, hi: each
    (N, 3)), such that the field is positive at every point beyond them: the surface lies in the hull so grown.

    Proof, for a point p beyond the face ``x = X + m`` of the hull (any face alike). p is at least
    ``m + g_j`` from add j's box, ``g_j = X - hi_j.x`` its gap to that face, so ``q_j = s_j floor_j((m + g_j) /
    s_j)`` (scale s_j, :meth:`EditBase.distance_floor`) bounds its world distance d_j from below. Three facts about
    the fold: ``smin(a, b, r) ≥ min(a, b) - r/4``, with equality to ``min(a, b)`` when ``|a - b| ≥ r``; a subtract
    never lowers the field (``smax(a, -d, r) ≥ a``); a paint leaves it unchanged. Let N be the smallest set of adds
    with ``q_j ≤ Q + 5 r_j / 4`` for all j in N, ``Q = Σ_N r_j / 4`` (a least fixed point), and require
    ``q_j > Q + r_j / 4`` on N. By induction over the fold, ``acc > Q_k`` after each step, Q_k the sum of ``r_j / 4``
    over the adds of N still to come: an add j in N gives ``acc ≥ min(acc', d_j) - r_j/4 > Q_k`` from
    ``acc' > Q_k + r_j/4`` and ``d_j ≥ q_j > Q + r_j/4``; an add j outside N has ``d_j > Q_k + 5 r_j / 4``, so either
    ``|acc' - d_j| ≥ r_j`` and ``acc = min(acc', d_j) > Q_k``, or ``acc' > d_j - r_j > Q_k + r_j/4`` and
    ``acc ≥ min(acc', d_j) - r_j/4 > Q_k``. The fold starts at +∞ and ends with Q = 0: f(p) > 0. Each margin is
    the smallest m for which the requirement holds, found by bisection; hard adds alone need none (f = min_j d_j).
    """
    blend = np.array([e.blend for e in adds], dtype=np.float64)
    if not blend.any():
        return np.zeros((2, 3))
    linear = np.array([e.floor_slope is not None for e in adds])
    slope = np.array([e.floor_slope or 0.0 for e in adds])
    curved = [(i, e) for i, e in enumerate(adds) if e.floor_slope is None]

    def holds(distance: np.ndarray) -> bool:
        q = np.where(linear, slope * distance, 0.0)  # a linear floor is scale-invariant: s · k (x / s) = k x
        for i, e in curved:
            q[i] = e.scale * e.distance_floor(distance[i] / e.scale)
        return _clear_of_the_surface(q, blend)

    def margin(gap: np.ndarray) -> float:
        top = float(blend.max()) * SMIN_REACH
        while not holds(top + gap):
            top *= 2.0
        bottom = 0.0
        for _ in range(48):
            mid = 0.5 * (bottom + top)
            bottom, top = (bottom, mid) if holds(mid + gap) else (mid, top)
        return top

    out = np.empty((2, 3))
    for axis in range(3):
        out[0, axis] = margin(lo[:, axis] - lo[:, axis].min())
        out[1, axis] = margin(hi[:, axis].max() - hi[:, axis])
    return out


def _clear_of_the_surface(q: np.ndarray, blend: np.ndarray) -> bool:
    """The requirement of :func:`surface_margins` at world-distance floors ``q``: ``q_j > Q + r_j / 4`` on N, where
    with ``key = q - 5 r / 4`` the adds join N in order of key (a stable sort) while their key is ≤ the sum of
    ``r / 4`` over those before them, and Q is that sum over N. A place in the order depends only on the smaller
    keys, so only the smallest keys are sorted (those up to the ``size``-th smallest, ties included), four times
    more each round until N closes among them; a round that does not close puts them all in N, so Q is at least
    their sum and one of them already too near for it answers no."""
    key, drop = q - SMIN_REACH * blend, SMIN_DROP * blend
    size = min(len(key), 256)
    while True:
        if size < len(key):
            candidates = np.flatnonzero(key <= np.partition(key, size - 1)[size - 1])
        else:
            candidates = np.arange(len(key))
        order = candidates[np.argsort(key[candidates], kind="stable")]
        partial = np.concatenate([[0.0], np.cumsum(drop[order])])
        closed = np.flatnonzero(key[order] > partial[:-1])
        if len(closed) or len(order) == len(key):
            near = order[: int(closed[0]) if len(closed) else len(order)]
            return bool(np.all(q[near] > partial[len(near)] + drop[near]))
        if np.any(q[order] <= partial[-1] + drop[order]):
            return False
        size *= 4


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

"""The scene format: models (edit lists), instances, camera, lights, environment and fog.

Conventions: right-handed, y up, metres; colours are linear sRGB; radiometric quantities use Mitsuba's units
(sun irradiance in W/m², spot and point intensity in W/sr, environment radiance in W/(m² sr)). Every record
is immutable and rejects unknown keys, NaN and infinity.
"""

from __future__ import annotations

import math
from pathlib import PurePosixPath
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from .primitives import (
    Direction,
    Edit,
    NonNegative,
    Positive,
    Quaternion,
    Record,
    Vec3,
    world_bounds,
)

FORMAT_NAME = "claybench-scene"
FORMAT_VERSION = 1

MAX_EDITS_PER_MODEL = 262_144
MAX_MODEL_RESOLUTION = 2048  # voxels along the longest axis of a model's bounds
MAX_MODEL_VOXELS = 2**32  # voxel grid cells of one model (32-bit voxel indices)
MAX_IMAGE_SIDE = 8192
MAX_INSTANCES = 65_536

Name = Annotated[str, Field(min_length=1, max_length=128, pattern=r"^[A-Za-z0-9_.\-]+$")]


def relative_path(value: str) -> str:
    """A path relative to the scene's folder that stays inside it (checked again against the real folder on load)."""
    p = PurePosixPath(value.replace("\\", "/"))
    if p.is_absolute() or (len(value) > 1 and value[1] == ":"):
        raise ValueError("must be a path relative to the scene file's folder, not an absolute path")
    if ".." in p.parts:
        raise ValueError("must stay inside the scene file's folder (no '..')")
    return value


RelativePath = Annotated[str, Field(min_length=1)]


class Model(Record):
    """An ordered edit list, inline (``edits``) or in a ``.npz`` sidecar (``edits_file``), plus its sampling.

    Exactly one of ``voxel_size`` (metres) and ``resolution`` (voxels along the longest side of the bounds).
    After loading, ``edits`` always holds the list; ``edits_file`` records where it is saved.
    """

    name: Name
    edits: tuple[Edit, ...] = ()
    edits_file: RelativePath | None = None
    voxel_size: Positive | None = None
    resolution: Annotated[int, Field(ge=8, le=MAX_MODEL_RESOLUTION)] | None = None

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
        dims = self.grid_dims(self.bounds())
        voxels = int(np.prod(dims, dtype=np.int64))
        if max(dims) > MAX_MODEL_RESOLUTION:
            raise ValueError(f"voxel_size: {max(dims)} voxels along the longest side, at most {MAX_MODEL_RESOLUTION}")
        if voxels > MAX_MODEL_VOXELS:
            raise ValueError(f"voxel_size: {voxels} voxels, at most {MAX_MODEL_VOXELS}")
        return self

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """A box containing the surface: the adds' boxes grown by blend / 4 (the most smin can lower the field)."""
        adds = [e for e in self.edits if e.op == "add"]
        lo, hi = world_bounds(adds)
        pad = np.array([e.blend for e in adds])[:, None] / 4.0
        return (lo - pad).min(axis=0), (hi + pad).max(axis=0)

    def voxel_pitch(self, bounds: tuple[np.ndarray, np.ndarray] | None = None) -> float:
        """Voxel edge length in metres."""
        if self.voxel_size is not None:
            return float(self.voxel_size)
        lo, hi = self.bounds() if bounds is None else bounds
        return float(np.max(hi - lo)) / self.resolution

    def sampled_resolution(self, bounds: tuple[np.ndarray, np.ndarray] | None = None) -> float:
        """Voxels along the longest side of :meth:`bounds` at :meth:`voxel_pitch` (not rounded: with
        ``voxel_size`` it need not be whole)."""
        lo, hi = self.bounds() if bounds is None else bounds
        return float(np.max(hi - lo)) / self.voxel_pitch((lo, hi))

    def grid_dims(self, bounds: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[int, int, int]:
        """Voxels per axis covering :meth:`bounds`."""
        lo, hi = self.bounds() if bounds is None else bounds
        pitch = self.voxel_pitch((lo, hi))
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


class Camera(Record):
    """Pinhole or thin-lens camera looking from ``position`` at ``target``; ``fov_y`` is vertical, in degrees."""

    type: Literal["pinhole", "thin_lens"] = "pinhole"
    position: Vec3 = (0.0, 1.0, 4.0)
    target: Vec3 = (0.0, 0.5, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    fov_y: Annotated[float, Field(gt=0, lt=180)] = 40.0
    resolution: tuple[
        Annotated[int, Field(ge=1, le=MAX_IMAGE_SIDE)], Annotated[int, Field(ge=1, le=MAX_IMAGE_SIDE)]
    ] = (640, 360)
    aperture_radius: NonNegative = 0.0
    focus_distance: Positive | None = None
    near_clip: Positive = 1e-2
    far_clip: Positive = 1e4

    @model_validator(mode="after")
    def _check(self):
        forward = np.subtract(self.target, self.position)
        if np.linalg.norm(forward) < 1e-9:
            raise ValueError("target: must differ from position")
        if np.linalg.norm(np.cross(forward, self.up)) < 1e-9 * np.linalg.norm(forward) * max(
            np.linalg.norm(self.up), 1e-30
        ):
            raise ValueError("up: must not be parallel to the viewing direction")
        if self.type == "thin_lens" and (self.aperture_radius <= 0 or self.focus_distance is None):
            raise ValueError("aperture_radius: a thin_lens camera needs aperture_radius > 0 and focus_distance")
        if self.type == "pinhole" and self.aperture_radius > 0:
            raise ValueError("aperture_radius: a pinhole camera has no aperture; use type 'thin_lens'")
        if self.near_clip >= self.far_clip:
            raise ValueError("near_clip: must be < far_clip")
        return self

    def scaled(self, factor: float) -> Camera:
        """The same view at ``factor`` × the resolution (each side rounded, at least 1 pixel)."""
        w, h = (max(1, round(side * factor)) for side in self.resolution)
        return self.model_copy(update={"resolution": (w, h)})


class Sun(Record):
    """Directional light; ``direction`` is the direction the light travels (from the sun into the scene)."""

    type: Literal["sun"] = "sun"
    direction: Direction = (-0.4, -1.0, -0.3)
    irradiance: NonNegative = 3.0
    colour: tuple[NonNegative, NonNegative, NonNegative] = (1.0, 1.0, 1.0)


class Spot(Record):
    """Spot light: full ``intensity`` inside ``inner_angle``, falling to 0 at ``outer_angle`` (half-angles, degrees),
    linearly in angle between them (:func:`shared_scene.lights.spot_falloff`)."""

    type: Literal["spot"] = "spot"
    position: Vec3
    direction: Direction
    intensity: NonNegative = 10.0
    colour: tuple[NonNegative, NonNegative, NonNegative] = (1.0, 1.0, 1.0)
    inner_angle: Annotated[float, Field(ge=0, lt=90)] = 20.0
    outer_angle: Annotated[float, Field(gt=0, lt=90)] = 30.0

    @model_validator(mode="after")
    def _cone(self):
        if self.inner_angle >= self.outer_angle:
            raise ValueError("inner_angle: must be < outer_angle")
        return self


class Point(Record):
    """Isotropic point light of ``intensity`` W/sr."""

    type: Literal["point"] = "point"
    position: Vec3
    intensity: NonNegative = 10.0
    colour: tuple[NonNegative, NonNegative, NonNegative] = (1.0, 1.0, 1.0)


Light = Annotated[Sun | Spot | Point, Field(discriminator="type")]


class ConstantEnvironment(Record):
    type: Literal["constant"] = "constant"
    radiance: tuple[NonNegative, NonNegative, NonNegative] = (0.5, 0.5, 0.5)


class GradientSky(Record):
    """Radiance by elevation: ``ground`` below the horizon, ``horizon`` → ``zenith`` as sin(elevation) goes 0 → 1."""

    type: Literal["gradient_sky"] = "gradient_sky"
    zenith: tuple[NonNegative, NonNegative, NonNegative] = (0.25, 0.45, 0.9)
    horizon: tuple[NonNegative, NonNegative, NonNegative] = (0.8, 0.85, 0.9)
    ground: tuple[NonNegative, NonNegative, NonNegative] = (0.25, 0.22, 0.2)


class EnvironmentMap(Record):
    """Lat-long EXR map (relative to the scene file's folder) scaled by ``scale``."""

    type: Literal["envmap"] = "envmap"
    path: RelativePath
    scale: NonNegative = 1.0

    @field_validator("path")
    @classmethod
    def _exr(cls, v):
        if not v.lower().endswith(".exr"):
            raise ValueError("must name an .exr file")
        return relative_path(v)


Environment = Annotated[ConstantEnvironment | GradientSky | EnvironmentMap, Field(discriminator="type")]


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
    lights: tuple[Light, ...] = ()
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

    def scaled(self, factor: float) -> Scene:
        """The same scene seen at ``factor`` × the camera's resolution (:meth:`Camera.scaled`)."""
        return self.model_copy(update={"camera": self.camera.scaled(factor)})

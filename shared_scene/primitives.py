"""Edits: the ten primitives of DESIGN.md with their parameters, as validated scene-file records.

An edit is a primitive in its own local frame, placed by a rigid transform with uniform scale
(``p_local = R⁻¹ (p - translation) / scale``, ``d_world = scale · d_local``), applied by an operation
(``add``, ``subtract``, ``paint``) with blend radius ``blend`` (world units), and carrying a linear-sRGB albedo
and a roughness. Distances are defined in :mod:`shared_scene.sdf` (Dr.Jit); this module holds the parameters,
their limits, the flat packing both the sidecar and the device use, and a conservative local bounding box.

Local frames (y is up):
  ellipsoid         radii (a, b, c) on x, y, z; a sphere when equal.
  cuboid            half_extents, edges rounded by ``rounding`` ≤ min(half_extents).
  cylinder          axis y, ``radius``, ``half_height``, edges rounded by ``rounding``.
  cone              axis y, ``radius_bottom`` at y = -half_height, ``radius_top`` at y = +half_height.
  torus             in the xz plane: ``major_radius`` of the core circle, ``minor_radius`` of the tube.
  biscuit           rounded disc in the xz plane: outer ``radius``, ``half_thickness`` ≤ radius.
  markoid           superellipsoid Σ |p_i / radii_i|^powers_i = 1, powers in [2, 16].
  triangular_prism  isosceles triangle in xy (base y = -height/2 of half width ``half_width``, apex
                    y = +height/2), extruded ±``half_depth`` along z.
  pyramid           square base |x|, |z| ≤ ``half_base`` at y = 0, apex at (0, height, 0).
  stroke            sphere swept along the cubic Bézier ``points`` with radius linear in t from radii[0] to
                    radii[1].
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from pathlib import PurePosixPath
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

PARAM_STRIDE = 14  # widest primitive: the stroke, 4 control points + 2 radii


class Record(BaseModel):
    """Base of every scene-file record: immutable, no unknown keys, no NaN or infinity."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Unit = Annotated[float, Field(ge=0, le=1)]
Vec3 = tuple[float, float, float]
PositiveVec3 = tuple[Positive, Positive, Positive]
Colour = tuple[Unit, Unit, Unit]
Power = Annotated[float, Field(ge=2, le=16)]


def relative_path(value: str) -> str:
    """A path relative to the scene's folder that stays inside it (checked again against the real folder on load)."""
    if "\0" in value:
        raise ValueError("must not hold a NUL character")
    p = PurePosixPath(value.replace("\\", "/"))
    if p.is_absolute() or (len(value) > 1 and value[1] == ":"):
        raise ValueError("must be a path relative to the scene file's folder, not an absolute path")
    if ".." in p.parts:
        raise ValueError("must stay inside the scene file's folder (no '..')")
    return value


RelativePath = Annotated[str, Field(min_length=1)]


MAX_NORMALISED = 1e150  # components of normalised vectors: their squares stay finite in float64


def _normalisable(v, what: str, smallest: float):
    """``v`` unchanged when ``v / |v|`` is exact in float64: no component so large that ``|v|²`` overflows, and
    ``|v|² ≥ smallest`` (so it neither underflows nor names no direction)."""
    if any(abs(c) > MAX_NORMALISED for c in v):
        raise ValueError(f"must be a {what} with components of magnitude at most {MAX_NORMALISED:g}")
    if sum(c * c for c in v) < smallest:
        raise ValueError(f"must be a nonzero {what}")
    return v


def _nonzero_quaternion(q):
    return _normalisable(q, "quaternion (w, x, y, z)", 1e-12)


def _nonzero_vector(v):
    return _normalisable(v, "vector", 1e-18)


Quaternion = Annotated[tuple[float, float, float, float], AfterValidator(_nonzero_quaternion)]
Direction = Annotated[Vec3, AfterValidator(_nonzero_vector)]

Operation = Literal["add", "subtract", "paint"]
OPERATIONS: tuple[str, ...] = ("add", "subtract", "paint")


def rotation_matrix(q: Quaternion | np.ndarray) -> np.ndarray:
    """Rotation matrix of the quaternion (w, x, y, z), normalised first; shape (..., 3, 3)."""
    q = np.asarray(q, dtype=np.float64)
    w, x, y, z = np.moveaxis(q / np.linalg.norm(q, axis=-1, keepdims=True), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


class EditBase(Record):
    """Fields shared by every edit. ``rotation`` is a quaternion (w, x, y, z), normalised when used."""

    op: Operation = "add"
    blend: NonNegative = 0.0
    translation: Vec3 = (0.0, 0.0, 0.0)
    rotation: Quaternion = (1.0, 0.0, 0.0, 0.0)
    scale: Positive = 1.0
    albedo: Colour = (0.8, 0.8, 0.8)
    roughness: Unit = 0.5

    PRIMITIVE_ID: ClassVar[int]
    EXACT: ClassVar[bool]  # exact Euclidean distance, or a documented 1-Lipschitz lower bound

    @classmethod
    def shape_fields(cls) -> tuple[str, ...]:
        """The primitive's own parameter fields, in packing order."""
        return tuple(n for n in cls.model_fields if n not in EditBase.model_fields and n != "type")

    def params(self) -> np.ndarray:
        """The primitive's parameters flattened in field order, zero-padded to PARAM_STRIDE."""
        flat = np.zeros(PARAM_STRIDE)
        values = np.concatenate([np.ravel(getattr(self, n)) for n in self.shape_fields()])
        flat[: values.size] = values
        return flat

    @classmethod
    @functools.cache
    def shape_layout(cls) -> tuple[tuple[str, tuple[int, ...]], ...]:
        """(field, shape) of each parameter field, in packing order."""
        sample = cls.model_construct()
        return tuple((n, np.shape(getattr(sample, n))) for n in cls.shape_fields())

    @classmethod
    def shape_from_params(cls, flat) -> dict:
        """Inverse of :meth:`params`: field name → value, shaped as the field's annotation."""
        out, i = {}, 0
        for name, shape in cls.shape_layout():
            n = int(np.prod(shape)) if shape else 1
            chunk = [float(x) for x in flat[i : i + n]]
            out[name] = chunk[0] if not shape else _nested_tuple(chunk, shape)
            i += n
        return out

    def local_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """A box (lo, hi) in local coordinates that contains the primitive."""
        raise NotImplementedError

    def distance_floor(self, delta):
        """A lower bound of the local signed distance at every point ``delta ≥ 0`` outside :meth:`local_bounds`
        (increasing in ``delta``): ``floor_slope · delta`` unless a bound overrides it."""
        return self.floor_slope * np.asarray(delta)

    @property
    def floor_slope(self) -> float | None:
        """k when :meth:`distance_floor` is ``k · delta``, else None. 1 wherever the distance is exact outside the
        primitive: the surface lies in the box, so it is at least as far as the box."""
        return 1.0


def world_bounds(edits: Sequence[EditBase]) -> tuple[np.ndarray, np.ndarray]:
    """Boxes (lo, hi), each (N, 3), in world coordinates that contain the placed primitives."""
    local = np.array([e.local_bounds() for e in edits], dtype=np.float64).reshape(-1, 2, 3)
    select = np.array([[(i >> a) & 1 for a in range(3)] for i in range(8)])  # corner i takes hi on axis a if set
    corners = np.where(select[None], local[:, 1:2, :], local[:, 0:1, :])  # (N, 8, 3)
    rot = rotation_matrix(np.array([e.rotation for e in edits], dtype=np.float64).reshape(-1, 4))
    scale = np.array([e.scale for e in edits], dtype=np.float64)[:, None, None]
    world = scale * np.einsum("nij,nkj->nki", rot, corners) + np.array([e.translation for e in edits])[:, None, :]
    return world.min(axis=1), world.max(axis=1)


def _nested_tuple(flat: list[float], shape: tuple[int, ...]):
    if len(shape) == 1:
        return tuple(flat)
    step = len(flat) // shape[0]
    return tuple(_nested_tuple(flat[i * step : (i + 1) * step], shape[1:]) for i in range(shape[0]))


def _box(half: np.ndarray | tuple) -> tuple[np.ndarray, np.ndarray]:
    half = np.asarray(half, dtype=np.float64)
    return -half, half


class Ellipsoid(EditBase):
    """Bound ``(|p / radii| - 1) · min(radii)``; exact for a sphere."""

    type: Literal["ellipsoid"] = "ellipsoid"
    radii: PositiveVec3 = (0.5, 0.5, 0.5)
    PRIMITIVE_ID: ClassVar[int] = 0
    EXACT: ClassVar[bool] = False

    def local_bounds(self):
        return _box(self.radii)

    @property
    def floor_slope(self) -> float:
        """``min(radii) / max(radii)``. With ``a_i = max(|p_i| - r_i, 0) / r_i`` and at least one a_i > 0 outside
        the box, ``|p / r|² ≥ Σ_{a_i>0} (1 + a_i)² ≥ 1 + 2|a|₁ + |a|² ≥ (1 + |a|)²``, so the bound
        ``(|p / r| - 1) · min(r) ≥ |a| · min(r) ≥ delta · min(r) / max(r)``."""
        return min(self.radii) / max(self.radii)


class Cuboid(EditBase):
    """Exact rounded box: ``|max(q, 0)| + min(max_i q_i, 0) - rounding``, ``q = |p| - (half_extents - rounding)``."""

    type: Literal["cuboid"] = "cuboid"
    half_extents: PositiveVec3 = (0.5, 0.5, 0.5)
    rounding: NonNegative = 0.0
    PRIMITIVE_ID: ClassVar[int] = 1
    EXACT: ClassVar[bool] = True

    @model_validator(mode="after")
    def _rounding_fits(self):
        if self.rounding > min(self.half_extents):
            raise ValueError("rounding: must be <= the smallest half extent")
        return self

    def local_bounds(self):
        return _box(self.half_extents)


class Cylinder(EditBase):
    """Exact rounded cylinder about y."""

    type: Literal["cylinder"] = "cylinder"
    radius: Positive = 0.5
    half_height: Positive = 0.5
    rounding: NonNegative = 0.0
    PRIMITIVE_ID: ClassVar[int] = 2
    EXACT: ClassVar[bool] = True

    @model_validator(mode="after")
    def _rounding_fits(self):
        if self.rounding > min(self.radius, self.half_height):
            raise ValueError("rounding: must be <= min(radius, half_height)")
        return self

    def local_bounds(self):
        return _box((self.radius, self.half_height, self.radius))


class Cone(EditBase):
    """Exact capped cone about y (a frustum when both radii are positive)."""

    type: Literal["cone"] = "cone"
    radius_bottom: NonNegative = 0.5
    radius_top: NonNegative = 0.0
    half_height: Positive = 0.5
    PRIMITIVE_ID: ClassVar[int] = 3
    EXACT: ClassVar[bool] = True

    @model_validator(mode="after")
    def _not_degenerate(self):
        if max(self.radius_bottom, self.radius_top) <= 0:
            raise ValueError("radius_bottom: radius_bottom and radius_top must not both be 0")
        return self

    def local_bounds(self):
        r = max(self.radius_bottom, self.radius_top)
        return _box((r, self.half_height, r))


class Torus(EditBase):
    """Exact ring torus ``|(|p.xz| - major_radius, p.y)| - minor_radius``, minor_radius ≤ major_radius."""

    type: Literal["torus"] = "torus"
    major_radius: Positive = 0.4
    minor_radius: Positive = 0.1
    PRIMITIVE_ID: ClassVar[int] = 4
    EXACT: ClassVar[bool] = True

    @model_validator(mode="after")
    def _ring(self):
        if self.minor_radius > self.major_radius:
            raise ValueError("minor_radius: must be <= major_radius (a spindle torus has no exact distance here)")
        return self

    def local_bounds(self):
        r = self.major_radius + self.minor_radius
        return _box((r, self.minor_radius, r))


class Biscuit(EditBase):
    """Exact rounded disc ``|(max(|p.xz| - (radius - half_thickness), 0), p.y)| - half_thickness``."""

    type: Literal["biscuit"] = "biscuit"
    radius: Positive = 0.5
    half_thickness: Positive = 0.1
    PRIMITIVE_ID: ClassVar[int] = 5
    EXACT: ClassVar[bool] = True

    @model_validator(mode="after")
    def _thickness_fits(self):
        if self.half_thickness > self.radius:
            raise ValueError("half_thickness: must be <= radius")
        return self

    def local_bounds(self):
        return _box((self.radius, self.half_thickness, self.radius))


class Markoid(EditBase):
    """Superellipsoid with per-axis powers; a 1-Lipschitz bound (see :func:`shared_scene.sdf.sd_markoid`)."""

    type: Literal["markoid"] = "markoid"
    radii: PositiveVec3 = (0.5, 0.5, 0.5)
    powers: tuple[Power, Power, Power] = (4.0, 4.0, 4.0)
    PRIMITIVE_ID: ClassVar[int] = 6
    EXACT: ClassVar[bool] = False

    def local_bounds(self):
        return _box(self.radii)

    def distance_floor(self, delta):
        """``((1 + delta / max(radii))^{2/E} - 1) · min(radii)``, E the largest power: outside the box, with a_i as
        for the ellipsoid and every power ≥ 2, ``H = Σ s_i^{e_i} ≥ Σ_{a_i>0} (1 + a_i)² ≥ (1 + |a|)²``, so
        ``H^{1/E} - 1 ≥ (1 + |a|)^{2/E} - 1`` and ``|a| ≥ delta / max(radii)``."""
        return (np.power(1.0 + np.asarray(delta) / max(self.radii), 2.0 / max(self.powers)) - 1.0) * min(self.radii)

    @property
    def floor_slope(self) -> None:
        return None


class TriangularPrism(EditBase):
    """Exact extruded isosceles triangle."""

    type: Literal["triangular_prism"] = "triangular_prism"
    half_width: Positive = 0.5
    height: Positive = 0.8
    half_depth: Positive = 0.3
    PRIMITIVE_ID: ClassVar[int] = 7
    EXACT: ClassVar[bool] = True

    def local_bounds(self):
        return _box((self.half_width, 0.5 * self.height, self.half_depth))


class Pyramid(EditBase):
    """Exact square pyramid standing on y = 0."""

    type: Literal["pyramid"] = "pyramid"
    half_base: Positive = 0.5
    height: Positive = 0.8
    PRIMITIVE_ID: ClassVar[int] = 8
    EXACT: ClassVar[bool] = True

    def local_bounds(self):
        b = self.half_base
        return np.array([-b, 0.0, -b]), np.array([b, self.height, b])


class Stroke(EditBase):
    """Sphere swept along a cubic Bézier; the curve is taken as STROKE_SEGMENTS chords (see sdf.sd_stroke)."""

    type: Literal["stroke"] = "stroke"
    points: tuple[Vec3, Vec3, Vec3, Vec3] = ((-0.5, 0.0, 0.0), (-0.2, 0.3, 0.0), (0.2, 0.3, 0.0), (0.5, 0.0, 0.0))
    radii: tuple[Positive, Positive] = (0.1, 0.05)
    PRIMITIVE_ID: ClassVar[int] = 9
    EXACT: ClassVar[bool] = False

    def local_bounds(self):
        pts = np.asarray(self.points)
        r = max(self.radii)
        return pts.min(axis=0) - r, pts.max(axis=0) + r


PRIMITIVES: tuple[type[EditBase], ...] = (
    Ellipsoid,
    Cuboid,
    Cylinder,
    Cone,
    Torus,
    Biscuit,
    Markoid,
    TriangularPrism,
    Pyramid,
    Stroke,
)
PRIMITIVE_BY_NAME: dict[str, type[EditBase]] = {c.model_fields["type"].default: c for c in PRIMITIVES}
assert [c.PRIMITIVE_ID for c in PRIMITIVES] == list(range(len(PRIMITIVES)))

Edit = Annotated[
    Ellipsoid | Cuboid | Cylinder | Cone | Torus | Biscuit | Markoid | TriangularPrism | Pyramid | Stroke,
    Field(discriminator="type"),
]

"""Small geometry helpers shared by the sculptures: quaternions (w, x, y, z, as in the scene format), edit
generators (spheres, dabs, strokes), the model builder, the framing camera and the studio lights.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..lights import GradientSky, Sun
from ..primitives import (
    EditBase,
    Ellipsoid,
    Stroke,
)
from ..scene import Camera, Instance, Model, Scene

SIDECAR_THRESHOLD = 256  # models with more edits than this are saved to a .npz sidecar
IDENTITY: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

Vec = tuple[float, float, float]
Quat = tuple[float, float, float, float]


def quat_axis_angle(axis: Sequence[float], degrees: float) -> Quat:
    """Rotation by ``degrees`` about ``axis``."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    h = math.radians(degrees) / 2.0
    s = math.sin(h)
    return (math.cos(h), float(a[0] * s), float(a[1] * s), float(a[2] * s))


def quat_mul(a: Quat, b: Quat) -> Quat:
    """Hamilton product ``a · b`` (apply b first, then a)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quats_y_to(directions: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions rotating +y onto each of the (N, 3) ``directions`` (vectorised)."""
    d = directions / np.linalg.norm(directions, axis=-1, keepdims=True)
    w = 1.0 + d[:, 1]
    q = np.stack([w, d[:, 2], np.zeros_like(w), -d[:, 0]], -1)  # axis y × d = (d_z, 0, -d_x)
    flip = w < 1e-9
    q[flip] = (0.0, 1.0, 0.0, 0.0)  # d = -y: half turn about x
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_y_to(direction: Sequence[float]) -> Quat:
    """The unit quaternion rotating +y onto ``direction``."""
    return tuple(float(c) for c in quats_y_to(np.asarray([direction], dtype=np.float64))[0])


def as_tuple(v) -> Vec:
    return (float(v[0]), float(v[1]), float(v[2]))


def unit_vectors(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


# Turning +y onto each axis (cylinders, cones, pyramids and biscuits are built about y).
Y_TO_X = quat_axis_angle((0, 0, 1), -90.0)
Y_TO_Z = quat_axis_angle((1, 0, 0), 90.0)


def sphere_edits(centres: np.ndarray, radii: np.ndarray, *, op: str, blend, albedo, roughness) -> list[EditBase]:
    """Sphere edits from arrays: ``centres`` (N, 3), ``radii`` (N,), per-edit or shared blend/albedo/roughness."""
    n = len(centres)
    blend = np.broadcast_to(np.asarray(blend, dtype=np.float64), (n,)).tolist()
    albedo = np.broadcast_to(np.asarray(albedo, dtype=np.float64), (n, 3)).tolist()
    roughness = np.broadcast_to(np.asarray(roughness, dtype=np.float64), (n,)).tolist()
    out: list[EditBase] = []
    for c, r, b, a, g in zip(centres.tolist(), radii.tolist(), blend, albedo, roughness, strict=True):
        out.append(Ellipsoid(op=op, translation=c, radii=(r, r, r), blend=b, albedo=a, roughness=g))
    return out


def dab_edits(centres, normals, radii, flatten, *, op, blend, albedo, roughness) -> list[EditBase]:
    """Ellipsoids flattened along the surface ``normals``: radii (r, flatten·r, r) with local y on the normal."""
    quats = quats_y_to(normals).tolist()
    n = len(centres)
    blend = np.broadcast_to(np.asarray(blend, dtype=np.float64), (n,)).tolist()
    albedo = np.broadcast_to(np.asarray(albedo, dtype=np.float64), (n, 3)).tolist()
    roughness = np.broadcast_to(np.asarray(roughness, dtype=np.float64), (n,)).tolist()
    out: list[EditBase] = []
    for c, q, r, b, a, g in zip(centres.tolist(), quats, radii.tolist(), blend, albedo, roughness, strict=True):
        out.append(
            Ellipsoid(op=op, translation=c, rotation=q, radii=(r, flatten * r, r), blend=b, albedo=a, roughness=g)
        )
    return out


def stroke_edits(points: np.ndarray, radii: np.ndarray, *, op: str, blend, albedo, roughness) -> list[EditBase]:
    """Stroke edits from arrays: ``points`` (N, 4, 3) Bézier control points, ``radii`` (N, 2)."""
    n = len(points)
    blend = np.broadcast_to(np.asarray(blend, dtype=np.float64), (n,)).tolist()
    albedo = np.broadcast_to(np.asarray(albedo, dtype=np.float64), (n, 3)).tolist()
    roughness = np.broadcast_to(np.asarray(roughness, dtype=np.float64), (n,)).tolist()
    out: list[EditBase] = []
    for p, r, b, a, g in zip(points.tolist(), radii.tolist(), blend, albedo, roughness, strict=True):
        out.append(Stroke(op=op, points=p, radii=r, blend=b, albedo=a, roughness=g))
    return out


def make_model(name: str, edits: Sequence[EditBase], resolution: int) -> Model:
    """A model with ``resolution``; edits beyond SIDECAR_THRESHOLD go to ``{name}.npz`` when saved."""
    sidecar = f"{name}.npz" if len(edits) > SIDECAR_THRESHOLD else None
    return Model(name=name, edits=tuple(edits), edits_file=sidecar, resolution=resolution)


def _framing_camera(
    model: Model,
    *,
    yaw: float = 30.0,
    pitch: float = 12.0,
    fov_y: float = 35.0,
    margin: float = 0.9,
    resolution=(640, 360),
    box=None,
) -> Camera:
    """A pinhole camera looking at ``box`` (default: the model's extent) from (yaw, pitch) degrees, all in view."""
    lo, hi = (np.asarray(c, dtype=np.float64) for c in (model.extent() if box is None else box))
    centre = (lo + hi) / 2.0
    radius = float(np.linalg.norm(hi - lo)) / 2.0
    distance = margin * radius / math.sin(math.radians(fov_y) / 2.0)
    y, p = math.radians(yaw), math.radians(pitch)
    direction = np.array([math.sin(y) * math.cos(p), math.sin(p), math.cos(y) * math.cos(p)])
    return Camera(
        position=as_tuple(centre + distance * direction),
        target=as_tuple(centre),
        fov_y=fov_y,
        resolution=resolution,
        far_clip=max(100.0, 10 * distance),
    )


def studio_lights() -> tuple:
    """A warm key sun from the upper left front."""
    return (Sun(direction=(-0.5, -0.8, -0.6), irradiance=3.0, colour=(1.0, 0.95, 0.88)),)


def single_model_scene(model: Model, **camera) -> Scene:
    """One model, one instance at the origin, a framing camera, a sun and a gradient sky."""
    return Scene(
        models=(model,),
        instances=(Instance(model=model.name),),
        camera=_framing_camera(model, **camera),
        lights=studio_lights(),
        environment=GradientSky(),
    )

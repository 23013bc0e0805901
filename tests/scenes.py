"""Scenes with closed forms that more than one test holds a renderer to (the reference here, the realtime frame in
its own tests): build them from the scene format, so both renderers read the same record.

The wall and the floor (:func:`wall_and_floor`): a tall wall standing on a floor, its face the plane z = 0 facing +z,
the floor's top the plane y = 0. A sun travelling along −z lights the wall's face head-on (irradiance E) and grazes
the floor, which it does not light. A floor point at distance x from the wall's foot then sees the wall's radiance
over the form factor of a strip of height H (infinitely wide): ``F(x) = ½ (1 − x / √(x² + H²))``
(:func:`strip_form_factor`); with Lambertian surfaces its radiance is ``ρ_f ρ_w (E/π) F(x)``, all of it light with
exactly one interreflection (camera → floor → wall → sun).

The project's BSDF is not Lambertian (Mitsuba's ``principled``: a retro-reflective diffuse lobe and a GGX lobe,
``/work/shared/research/principled-bsdf.md``): at roughness 1 and albedo 0.8 it brightens the floor by 11–19 % over
``ρ_f ρ_w (E/π) F(x)`` for x from 0.8 m down to 0.05 m (H = 1 m), most of it the retro-reflection at grazing
angles. :func:`floor_radiance` integrates the real BSDF (``mi.BSDF.eval``) over the finite wall instead: the exact
expectation for this scene, up to the mesh.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np

from offline.translate import PRINCIPLED
from offline.variant import mitsuba_variant
from shared_scene.camera import CameraFrame
from shared_scene.lights import ConstantEnvironment, Sun
from shared_scene.primitives import Cuboid
from shared_scene.scene import Camera, Fog, Instance, Model, Scene

WALL_HEIGHT = 1.0  # H, metres
WALL_WIDTH = 6.0  # along x, centred on x = 0
FLOOR_DEPTH = 1.8  # the floor runs from the wall's face to z = FLOOR_DEPTH
THICKNESS = 0.2  # of the wall (behind its face) and of the floor (below its top)
SUN_AT_THE_WALL = (0.0, 0.0, -1.0)  # horizontal, head-on at the wall's face, grazing the floor
# Straight down at the floor in front of the wall, z from about 0.02 m to 1.02 m, rows going away from the wall.
FLOOR_VIEW = Camera(position=(0.0, 3.0, 0.52), target=(0.0, 0.0, 0.52), up=(0.0, 0.0, -1.0), fov_y=18.9,
                    resolution=(32, 32))  # fmt: skip


def wall_and_floor(
    sun_direction=SUN_AT_THE_WALL,
    irradiance: float = 3.0,
    sky=(0.0, 0.0, 0.0),
    camera: Camera = FLOOR_VIEW,
    floor_albedo: float = 0.8,
    wall_albedo: float = 0.8,
    roughness: float = 1.0,
    resolution: int = 64,
    fog: Fog | None = None,
) -> Scene:
    """The wall and the floor (module docstring), one model of two cuboids, grey materials."""
    floor = Cuboid(
        half_extents=(WALL_WIDTH / 2, THICKNESS / 2, (FLOOR_DEPTH + THICKNESS) / 2),
        translation=(0.0, -THICKNESS / 2, (FLOOR_DEPTH - THICKNESS) / 2),
        albedo=(floor_albedo,) * 3,
        roughness=roughness,
    )
    wall = Cuboid(
        half_extents=(WALL_WIDTH / 2, WALL_HEIGHT / 2, THICKNESS / 2),
        translation=(0.0, WALL_HEIGHT / 2, -THICKNESS / 2),
        albedo=(wall_albedo,) * 3,
        roughness=roughness,
    )
    return Scene(
        models=(Model(name="corner", edits=(floor, wall), resolution=resolution),),
        instances=(Instance(model="corner"),),
        camera=camera,
        lights=(Sun(direction=sun_direction, irradiance=irradiance),),
        environment=ConstantEnvironment(radiance=sky),
        fog=fog,
    )


def strip_form_factor(x, height: float = WALL_HEIGHT):
    """The form factor from a floor point at distance ``x`` from the wall's foot to a wall of ``height``, infinitely
    wide: ``½ (1 − x / √(x² + H²))``."""
    x = np.asarray(x, dtype=np.float64)
    return 0.5 * (1.0 - x / np.sqrt(x * x + height * height))


def floor_points(camera: Camera = FLOOR_VIEW) -> np.ndarray:
    """(H, W, 3): where each pixel centre's ray meets the floor's plane y = 0."""
    frame = CameraFrame.of(camera)
    w, h = camera.resolution
    y, x = np.mgrid[0:h, 0:w] + 0.5
    o, d = frame.pinhole_ray(x.ravel(), y.ravel())
    return (o - (o[:, 1] / d[:, 1])[:, None] * d).reshape(h, w, 3)


def floor_radiance(
    point,
    eye,
    irradiance: float = 3.0,
    floor_albedo: float = 0.8,
    wall_albedo: float = 0.8,
    roughness: float = 1.0,
    lambertian: bool = False,
    n: int = 256,
) -> float:
    """The radiance towards ``eye`` of the floor at ``point`` (y = 0) lit by the sunlit wall of the module docstring,
    its finite width included: ``∫ f_f(ω_eye, ω) f_w(−ω, n_w) E cos θ_f dω`` over the wall, by the midpoint rule in
    the angles that the wall's extent subtends (n × n; n = 256 is converged to 0.01 %), with Mitsuba's own BSDF: the
    project's ``principled``, or with ``lambertian`` its ``diffuse``."""
    mitsuba_variant()
    px, _, x = (float(v) for v in point)
    s = (np.arange(n) + 0.5) / n
    left, right = np.arctan2(WALL_WIDTH / 2 + px, x), np.arctan2(WALL_WIDTH / 2 - px, x)
    phi = -left + s * (left + right)
    u, du = px + x * np.tan(phi), x / np.cos(phi) ** 2 * (left + right) / n
    theta = s * np.arctan2(WALL_HEIGHT, x)
    v, dv = x * np.tan(theta), x / np.cos(theta) ** 2 * np.arctan2(WALL_HEIGHT, x) / n
    area = np.outer(dv, du).ravel()
    uu, vv = np.meshgrid(u - px, v)
    to_wall = np.stack([uu.ravel(), vv.ravel(), np.full(uu.size, -x)], -1)
    r = np.linalg.norm(to_wall, axis=1)
    to_wall /= r[:, None]
    solid_angle = (x / r) * area / r**2
    view = np.subtract(eye, point)
    view = np.tile(view / np.linalg.norm(view), (len(r), 1))

    def floor_frame(w):  # the floor's local frame: normal +y
        return np.stack([w[:, 0], -w[:, 2], w[:, 1]], -1)

    sun = np.tile([0.0, 0.0, 1.0], (len(r), 1))  # towards the sun, the wall's normal
    wall = _eval(lambertian, wall_albedo, roughness, -to_wall, sun) * irradiance
    floor = _eval(lambertian, floor_albedo, roughness, floor_frame(view), floor_frame(to_wall))
    return float(np.sum(floor * wall * solid_angle))


def _eval(lambertian: bool, albedo: float, roughness: float, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """Mitsuba's ``eval`` (cosine included) of a grey BSDF for local directions (N, 3), its first channel."""
    grey = {"type": "rgb", "value": [albedo] * 3}
    if lambertian:
        plugin = mi.load_dict({"type": "diffuse", "reflectance": grey})
    else:
        plugin = mi.load_dict({**PRINCIPLED, "base_color": grey, "roughness": roughness})

    def vectors(a):
        return mi.Vector3f(*(mi.Float(np.ascontiguousarray(a[:, i], dtype=np.float32)) for i in range(3)))

    si = dr.zeros(mi.SurfaceInteraction3f, len(wi))
    si.sh_frame = mi.Frame3f(mi.Vector3f(0.0, 0.0, 1.0))
    si.wi = vectors(wi)
    return np.asarray(plugin.eval(mi.BSDFContext(), si, vectors(wo)).x, dtype=np.float64)

"""The environment's light in the frame, the ``direct.environment`` layer (the reference stage of that name: the
environment alone, one bounce, the fog attenuating but not scattering).

- A covered pixel: ``T_c (albedo R_d(μ, r) L̄_d + R_s(μ, r) L̄_s(ρ, r) T_ρ AO)``, the split sum of :mod:`.sky` with
  L̄_d and AO from the AO rays (:mod:`.ao`); μ = n·v, ρ = 2 (n·v) n − v the mirror direction (v towards the eye),
  T_c the fog's transmittance along the camera ray and T_ρ towards the sky along ρ (both 1 without fog).
- An empty pixel: the sky along its camera ray, ``L(d) T(0, ∞)``.
"""

from __future__ import annotations

import drjit as dr

from shared_scene.backend import array_module
from shared_scene.field import opaque_vector
from shared_scene.layers import AO, ENVIRONMENT, direct
from shared_scene.scene import Scene

from .ao import AmbientOcclusion
from .fog import Medium, pixel_rays
from .sky import Sky, directional_albedo
from .stage import FrameContext, Output, Stage
from .surface import Surface

_m = array_module()
Float, Array3f = _m.Float, _m.Array3f


def environment_light(
    surface: Surface, scene: Scene, sky: Sky, occlusion: AmbientOcclusion | None, medium: Medium | None, settings,
    seed: int, frame: int,
):  # fmt: skip
    """The ``direct.environment`` device image (Array3f over H·W; module docstring); ``occlusion`` None when no
    pixel is covered (the sky alone)."""
    out = dr.zeros(Array3f, surface.shape[0] * surface.shape[1])
    if occlusion is not None:
        out = surface.image(_surface_light(surface, scene, sky, occlusion, medium))
    o, ray, _ = pixel_rays(scene, settings, seed, frame)
    empty = dr.full(_m.Bool, True, dr.width(ray.x))
    if surface.count:
        dr.scatter(empty, False, surface.pixel)
    pixel = dr.compress(empty)
    if dr.width(pixel):
        d = dr.normalize(dr.gather(Array3f, ray, pixel))
        background = sky.radiance(d)
        if medium is not None:
            background *= medium.transmittance(o, d, dr.full(Float, dr.inf, dr.width(d)))
        dr.scatter(out, background, pixel)
    dr.eval(out)
    return out


def _surface_light(surface: Surface, scene: Scene, sky: Sky, occlusion: AmbientOcclusion, medium: Medium | None):
    """The split sum at the covered pixels (module docstring)."""
    eye = opaque_vector(scene.camera.position)
    p, n = surface.p, surface.n
    v = dr.normalize(eye - p)
    mu = dr.maximum(dr.dot(n, v), 0.0)
    reflected = 2.0 * mu * n - v
    r_d, r_s = directional_albedo(mu, surface.roughness)
    specular = sky.specular(reflected, surface.roughness) * (r_s * occlusion.ao)
    if medium is not None:
        specular *= medium.transmittance(p, reflected, dr.inf)
    value = surface.albedo * r_d * occlusion.sky + specular
    if medium is not None:
        view = p - eye
        value *= medium.transmittance(eye, dr.normalize(view), dr.norm(view))
    return value


class EnvironmentStage(Stage):
    """The ``direct.environment`` layer, added to the radiance, where the environment emits."""

    name, timer = direct(ENVIRONMENT), "environment"

    def layers(self, scene: Scene) -> tuple[str, ...]:
        return (self.name,)

    def enabled(self, ctx: FrameContext) -> bool:
        return ctx.settings.lighting and ctx.sky is not None and ctx.sky.emits

    def run(self, ctx: FrameContext) -> Output:
        occlusion = ctx.products.get(AO)
        image = environment_light(
            ctx.surface, ctx.scene, ctx.sky, occlusion, ctx.medium, ctx.settings, ctx.seed, ctx.frame
        )
        return Output({self.name: image}, image)

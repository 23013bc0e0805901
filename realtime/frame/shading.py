"""Deferred direct lighting: per covered pixel of the gbuffer, the sum over the scene's lights of the shared BSDF
(:func:`shared_scene.bsdf.principled_eval`, cosine included) times what the light delivers there
(:meth:`shared_scene.lights.Light.incident`), each light also kept alone as ``direct.light_<i>``.

``L = Σ_k f(wi, wo_k) cos θ_k · E_k(p) · V_k(p)``, with p the pixel's world position, ``wi`` towards the eye (the
pinhole: a thin lens's blur is the splatter's, its per-sample view directions are not modelled), ``wo_k`` towards
light k and the shading frame built on the gbuffer normal (the BSDF is isotropic, so any tangent serves).
Visibility V comes from each light's shadow maps (:mod:`realtime.frame.shadows`), or is 1 with shadows off; in fog,
each term is attenuated along the light's way and the camera ray (:mod:`realtime.frame.fog`). The environment's
light is :mod:`.environment`'s.
"""

from __future__ import annotations

import drjit as dr

from shared_scene.backend import array_module
from shared_scene.bsdf import principled_eval
from shared_scene.field import opaque_vector
from shared_scene.layers import direct, light_key
from shared_scene.scene import Scene

from .fog import Medium, surface_transmittance
from .stage import FrameContext, Output, Stage
from .surface import Surface

_m = array_module()
Float, Array3f = _m.Float, _m.Array3f


def shading_frame(n):
    """An orthonormal tangent frame (s, t) about the unit normals ``n`` (Duff et al. 2017, branch-free)."""
    sign = dr.select(n.z >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + n.z)
    b = n.x * n.y * a
    s = Array3f(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x)
    t = Array3f(b, sign + n.y * n.y * a, -n.y)
    return s, t


def to_local(v, s, t, n):
    return Array3f(dr.dot(v, s), dr.dot(v, t), dr.dot(v, n))


def from_local(v, s, t, n):
    """The world vector of ``v``'s coordinates in the frame (s, t, n): the inverse of :func:`to_local`."""
    return s * v.x + t * v.y + n * v.z


def direct_light(
    surface: Surface, scene: Scene, visibility: dict | None = None, medium: Medium | None = None
) -> tuple[dict, object]:
    """``direct.light_<i>`` of each light over the covered pixels of ``surface`` and their sum, as device images
    (:meth:`Surface.image`, 0 where nothing is drawn); ``visibility[k]`` multiplies light k where
    given (:func:`realtime.frame.shadows.visibilities`); in a ``medium``, so does what the fog leaves of the light on
    its way to the surface and on to the eye (:func:`realtime.frame.fog.surface_transmittance`)."""
    p, n = surface.p, surface.n
    eye = opaque_vector(scene.camera.position)
    s, t = shading_frame(n)
    wi = to_local(dr.normalize(eye - p), s, t, n)
    layers, total = {}, dr.zeros(Array3f, surface.count)
    for k, light in enumerate(scene.lights):
        towards, received = light.incident(p)
        value = principled_eval(wi, to_local(towards, s, t, n), surface.albedo, surface.roughness) * received
        if visibility and k in visibility:
            value *= visibility[k]
        if medium is not None:
            value *= surface_transmittance(medium, light, eye, p, towards)
        total += value
        layers[direct(light_key(k))] = value
    out = {name: surface.image(v) for name, v in layers.items()}
    total = surface.image(total)
    dr.eval(*out.values(), total)
    return out, total


class DirectLight(Stage):
    """The deferred direct light of every light, shadowed by the lights' visibility where looked up, in the fog
    where there is one; black where nothing is drawn."""

    name, timer = "direct", "shading"

    def layers(self, scene: Scene) -> tuple[str, ...]:
        return tuple(direct(light_key(k)) for k in range(len(scene.lights)))

    def run(self, ctx: FrameContext) -> Output:
        if not ctx.drawn:
            black = dr.zeros(Array3f, ctx.surface.shape[0] * ctx.surface.shape[1])
            return Output(dict.fromkeys(self.layers(ctx.scene), black), black)
        layers, total = direct_light(ctx.surface, ctx.scene, ctx.products.get("shadow.lookup"), ctx.medium)
        return Output(layers, total)

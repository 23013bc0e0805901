"""Stochastic ambient occlusion and sky light: per covered pixel, ``ao_rays`` cosine-distributed rays about the
gbuffer normal, each traced through the z-buffer (near range), then the voxel cascades (far range, :mod:`.voxels`),
up to ``ao_distance``. A ray returns 0 when it is blocked, else the sky's radiance in its direction.

Directions. Ray j of N at pixel (x, y) in frame f takes its square sample from stratum
``s = (B[y mod b][x mod b] + o + j · b² / N) mod b²`` of a b×b grid (B the b×b Bayer matrix, o = (f + h(seed))
mod b²; b = 4 for the AO rays, 8 for the bounce's own, :mod:`.bounce`), jittered uniformly inside it, and maps it
to the cosine-weighted hemisphere (Malley: ``(√u₁ cos 2πu₂, √u₁ sin 2πu₂, √(1 − u₁))``). Neighbouring pixels take
different strata, and over b² frames a pixel takes each stratum once, so TAA integrates a stratified estimate; any
one frame is unbiased, its stratum being uniform over the seeds.

Estimates, per pixel, with b_j = 1 when ray j is blocked:

- ``AO = (1/N) Σ (1 − b_j)``: the unoccluded fraction within ``ao_distance``, the reference's AO (:mod:`offline.aov`);
- ``L̄_d = (1/N) Σ (1 − b_j) L(ω_j) T(ω_j)``: the cosine-weighted mean of the sky's radiance L, seen through the
  fog's transmittance T towards it (1 without fog), over the open rays; the diffuse sky light is
  ``albedo · R_d · L̄_d`` (:mod:`.sky`). Occluders beyond ``ao_distance`` do not shade the sky light: that is bias
  against the reference's ``direct.environment``, which traces to infinity.

Near range (``ao_trace`` "zbuffer" or "both"). ``ao_screen_steps`` points ``q = x + ε n + t ω``, t stratified over
[ε, t_h] with one jitter per ray, each projected to the pixel it falls in (the frame's jitter included); the ray is
blocked where the z-buffer there holds a surface in front of q by more than the depth bias and by less than
``ao_thickness``, ``z_b + β < z_q < z_b + ao_thickness``, and q lies in the world box of the instance drawn there
(a surface is solid behind its front only inside its own instance's box: without that test a small occluder
shades everything up to ``ao_thickness`` behind its outline, the floor under a hovering ball included). ε is a
pixel's footprint at x's depth and β ``ao_depth_bias`` pixels' footprint at z_b (the splats' depth error). Points
off screen or on empty pixels see nothing. ``t_h`` is ``ao_handoff`` voxels of the finest cascade that holds x with
both parts, all of ``ao_distance`` with the z-buffer only.

Far range (``ao_trace`` "cascades" or "both"): the cascades from ``t_h`` (0 with cascades only) to ``ao_distance``,
lifted off x's own surface by ``ao_lift`` voxels (:meth:`.voxels.VoxelCascades.blocked`).
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import device_array, device_points
from shared_scene.layers import AO
from shared_scene.scene import Scene

from ..gbuffer import NO_ID
from ..sampling import cosine_hemisphere, mix, run_keys, uniform
from ..settings import FrameSettings
from ..splat.view import View
from .cascades import instance_boxes
from .fog import Medium
from .shading import from_local, shading_frame
from .sky import Sky
from .stage import FrameContext, Output, Stage
from .surface import Surface
from .voxels import VoxelCascades

_m = array_module()
Float, UInt32, Int32, Bool, Array3f = _m.Float, _m.UInt32, _m.Int32, _m.Bool, _m.Array3f


def bayer(n: int) -> tuple[int, ...]:
    """The n×n Bayer matrix, row-major (n a power of two): ``B_2n = [[4B, 4B + 2], [4B + 3, 4B + 1]]``."""
    b = np.zeros((1, 1), dtype=np.int64)
    while len(b) < n:
        b = np.block([[4 * b, 4 * b + 2], [4 * b + 3, 4 * b + 1]])
    return tuple(int(v) for v in b.ravel())


@dataclass(frozen=True)
class Rays:
    """Rays from covered pixels, ``rays`` per pixel, pixel-major: each ray's pixel (its index in the
    :class:`.surface.Surface`), world direction, whether it is blocked within the reach, and where (the z-buffer
    surface or the cascades' sample that blocked it; undefined where open)."""

    k: object
    d: object
    hit: object
    at: object
    rays: int


@dataclass(frozen=True)
class AmbientOcclusion:
    """Per covered pixel (a :class:`.surface.Surface`'s order): ``ao`` (Float) and ``sky`` = L̄_d (Array3f), and the
    rays they came from through the z-buffer ``view``."""

    ao: object
    sky: object
    rays: Rays
    view: ScreenView


def stratified_directions(surface: Surface, rays: int, seed: int, frame: int, block: int = 4, salt: int = 0xA0):
    """(pixel of each ray, its world direction, its jitter along the march): ``rays`` per covered pixel,
    pixel-major, stratified over ``block`` × ``block`` pixels (module docstring, Directions; ``salt`` keys the
    random numbers of one use apart from another's)."""
    strata = block * block
    w = surface.shape[1]
    lane = dr.arange(UInt32, surface.count * rays)
    k, j = lane // rays, lane % rays
    pixel = dr.gather(UInt32, surface.pixel, k)
    keys = run_keys(seed, frame)
    dither = dr.gather(UInt32, device_array(bayer(block), UInt32), (pixel // w % block) * block + pixel % w % block)
    stratum = (dither + keys[1] + mix(keys[0], salt) + j * (strata // rays)) % strata
    u1 = (Float(stratum % block) + uniform(*keys, salt << 8 | 0xC1, pixel, j)) / block
    u2 = (Float(stratum // block) + uniform(*keys, salt << 8 | 0xC2, pixel, j)) / block
    n = dr.gather(Array3f, surface.n, k)
    d = from_local(cosine_hemisphere(u1, u2), *shading_frame(n), n)
    return k, d, uniform(*keys, salt << 8 | 0xC3, pixel, j)


@dataclass(frozen=True)
class ScreenView:
    """The z-buffer as the march sees it: the surface's depth and instance per pixel (∞ and ``NO_ID`` where empty),
    each instance's world box, and the splatter's view of the camera that projects into it, jitter included."""

    depth: object  # Float, H·W
    position: object  # Array3f, H·W: the drawn surface's world position
    instance: object  # UInt32, H·W
    box_lo: object  # Array3f, one per instance
    box_hi: object
    view: View

    @classmethod
    def of(cls, surface: Surface, scene: Scene, settings: FrameSettings, seed: int, frame: int) -> ScreenView:
        h, w = surface.shape
        instance = dr.full(UInt32, NO_ID, h * w)
        if surface.count:
            dr.scatter(instance, surface.instance, surface.pixel)
        boxes = instance_boxes(scene, frame * settings.frame_dt)
        view = View.of(scene, settings, seed, frame)
        lo, hi = device_points(boxes[:, 0]), device_points(boxes[:, 1])
        return cls(surface.depth, surface.position_image, instance, lo, hi, view)

    def footprint(self, z):
        """A pixel's size in metres at view depth z."""
        return z / self.view.f_px

    def march(self, x, n, d, t_end, steps: int, jitter, thickness: float, depth_bias: float):
        """(blocked, where) of each ray from x (normal n, direction d) through the z-buffer over [ε, t_end] (module
        docstring, Near range): ``where`` is the world position of the drawn surface that blocks it."""
        view = self.view
        w, h = view.frame.width, view.frame.height
        eps = self.footprint(dr.dot(x - view.vec("position"), view.vec("forward")))
        origin = x + eps * n
        span = dr.maximum(t_end - eps, 0.0)

        def body(i, hit, at):
            t = eps + (Float(i) + jitter) * span / steps
            q = origin + t * d
            px, py, z = view.project(q)
            px, py = px + view.jitter[0], py + view.jitter[1]
            on = (z > 0.0) & (px >= 0.0) & (py >= 0.0) & (px < w) & (py < h)
            pixel = UInt32(Int32(py)) * w + UInt32(Int32(px))
            zb = dr.gather(Float, self.depth, pixel, on)
            front = on & (z > zb + depth_bias * self.footprint(zb)) & (z < zb + thickness)
            inst = dr.gather(UInt32, self.instance, pixel, front)
            lo, hi = dr.gather(Array3f, self.box_lo, inst, front), dr.gather(Array3f, self.box_hi, inst, front)
            blocked = front & dr.all((q >= lo) & (q <= hi))
            at = dr.select(blocked, dr.gather(Array3f, self.position, pixel, blocked), at)
            return i + 1, hit | blocked, at

        width = dr.width(x)
        start = (dr.zeros(UInt32, width), dr.zeros(Bool, width), dr.zeros(Array3f, width))
        _, hit, at = dr.while_loop(start, lambda i, hit, at: ~hit & (i < steps), body)
        return hit, at


def trace(surface: Surface, view: ScreenView, settings: FrameSettings, cascades: VoxelCascades | None, k, d, jitter):
    """(blocked, where) of rays from the covered pixels ``k`` in directions ``d`` (module docstring, Near and Far
    range): the z-buffer ``view`` near, the ``cascades`` far (None: not built), as ``settings.ao_trace`` says."""
    reach = dr.opaque(Float, settings.ao_distance)
    x, n = dr.gather(Array3f, surface.p, k), dr.gather(Array3f, surface.n, k)
    screen, far = settings.ao_trace in ("zbuffer", "both"), settings.ao_trace in ("cascades", "both")
    far = far and cascades is not None
    handoff = dr.zeros(Float, dr.width(k))
    hit, at = dr.zeros(Bool, dr.width(k)), dr.zeros(Array3f, dr.width(k))
    if screen:
        handoff = dr.minimum(reach, settings.ao_handoff * cascades.finest_voxel(x)) if far else reach
        hit, at = view.march(x, n, d, handoff, settings.ao_screen_steps, jitter, settings.ao_thickness,
                             settings.ao_depth_bias)  # fmt: skip
    if far:
        hit, at = cascades.march(x, n, d, handoff, reach, hit, at, lift=settings.ao_lift)
    return hit, at


def ambient_occlusion(
    surface: Surface,
    view: ScreenView,
    settings: FrameSettings,
    cascades: VoxelCascades | None,
    sky: Sky | None,
    medium: Medium | None,
    seed: int,
    frame: int,
) -> AmbientOcclusion:
    """AO and L̄_d of every covered pixel of ``surface`` (module docstring): the z-buffer is ``view``, the far range
    ``cascades`` (None: not traced), the sky ``sky`` (None: L̄_d is 0), seen through ``medium`` where given."""
    rays = settings.ao_rays
    k, d, jitter = stratified_directions(surface, rays, seed, frame)
    hit, at = trace(surface, view, settings, cascades, k, d, jitter)
    open_ = dr.select(hit, 0.0, 1.0)
    ao = dr.block_sum(open_, rays) / rays
    light = dr.zeros(Array3f, dr.width(k))
    if sky is not None and sky.emits:
        light = sky.radiance(d) * open_
        if medium is not None:
            light *= medium.transmittance(dr.gather(Array3f, surface.p, k), d, dr.inf)
    out = AmbientOcclusion(ao, dr.block_sum(light, rays) / rays, Rays(k, d, hit, at, rays), view)
    dr.eval(out.ao, out.sky, hit, at)
    return out


class OcclusionStage(Stage):
    """The ``AO`` layer and, for the environment's light, the occlusion of every covered pixel (0 where nothing is
    drawn): the z-buffer near, the voxel cascades far where they were built and ``ao_trace`` marches them."""

    name, timer = AO, "ao"

    def layers(self, scene: Scene) -> tuple[str, ...]:
        return (AO,)

    def enabled(self, ctx: FrameContext) -> bool:
        return ctx.settings.lighting and ctx.sky is not None

    def run(self, ctx: FrameContext) -> Output:
        surface, s = ctx.surface, ctx.settings
        image = dr.zeros(Float, surface.shape[0] * surface.shape[1])
        if not ctx.drawn:
            return Output({AO: image})
        view = ScreenView.of(surface, ctx.scene, s, ctx.seed, ctx.frame)
        far = ctx.products.get("ao.voxels")
        occlusion = ambient_occlusion(surface, view, s, far, ctx.sky, ctx.medium, ctx.seed, ctx.frame)
        return Output({AO: surface.image(occlusion.ao)}, products=occlusion)

"""Light between surfaces, the ``indirect`` layer: the seed's RGB emissive cascades, gathered along the AO rays.

Radiance cascades. Beside the 1-bit occupancy cascades (:mod:`.voxels`), the same nested cubes at
``bounce_cascade_size``³ cells (a cell is ``ao_cascade_size / bounce_cascade_size`` occupancy voxels a side, on
the same grid), built every frame from the LOD-adapted points, each cascade from its own LOD (:func:`.voxels.
cascade_points`), a point coarser than a cell adding to the k³ block of cells about it as it sets the occupancy's
(:func:`.voxels.block_cells`). A cell holds the mean over its points (summed in fixed point, so that the sum does
not depend on the order of the atomics) of their diffuse outgoing radiance

``L_p = (1/π) Σ_k E_k (n·l_k)⁺ V_k T_k R(μ_k) + R̄ L̄(n) O_p``,

the shared BSDF's mean outgoing radiance over cosine-distributed directions (the isotropic radiance a cell can
hold): every light k's irradiance E_k, its visibility V_k looked up in the same shadow maps as the frame's pixels
(:mod:`.shadows`) and the fog's transmittance T_k on the light's way (:func:`.fog.light_transmittance`), reflected
with R(μ_k) = ρ R_d(μ_k, r) + R_s(μ_k, r), both lobes' directional albedo at the light's incidence μ_k (by
reciprocity, what the lobe sends into the hemisphere; ρ the point's albedo, r its roughness); and the sky: L̄(n)
its cosine-weighted mean radiance about the point's normal, taken as the roughest level of the prefiltered sky
(:mod:`.sky`; exact for a constant sky), reflected with R̄ = ρ R̄_d(r) + R̄_s(r), the lobes' albedo averaged over
cosine-distributed incidence (:func:`.sky.hemispherical_albedo`), times O_p, one cosine-distributed ray from the
point marched through the occupancy cascades to ``ao_distance``: 1 when open, 0 when blocked (one ray per point,
its noise averaged by the cell's points).

Gather. The rays are the AO rays (``bounce_rays`` = 0, :mod:`.ao`: their 4×4 strata) or ``bounce_rays`` rays of
their own per pixel, stratified over 8×8 pixel blocks (64 strata), traced the same way. A ray blocked in the
cascades returns the radiance cell at the sample that blocked it; a ray blocked in the z-buffer returns the
radiance cell at the world position of the drawn surface it met. A ray open at ``ao_distance`` marches on through
the radiance cascades themselves, a cell a step (:func:`.voxels.march_cascades`; a cell with points blocks it), to
``bounce_distance`` (the light of the ground far away reaches the sculpture on it). All read this frame's
cascades, so the z-buffer part's light is the cell's, not the pixel's own direct light: the pixel's direct layer
is its radiance towards the camera (its specular lobe included), and the sky's share at that pixel is made by the
stage this one gathers along. A cell without points returns the next coarser cascade's cell, 0 where none has
points. An open ray returns 0 (the sky is :mod:`.environment`'s). So, per pixel, ``L̄_b = (1/N) Σ_j b_j L(c_j)``.

Filter. ``bounce_filter`` > 0: L̄_b averaged over the (2r + 1)² window of covered pixels, each weighted by
``exp(−(n·(p' − p) / (σ z))²) · ((n·n')⁺)⁸`` (σ = :data:`PLANE_SIGMA` of the view depth z), the seed's bilateral
filter: depth- and normal-aware, it keeps edges and averages the strata of a block. It runs separably, a pass
along the rows and one along the columns, which differs from the full window only where the weights vary along
both.

Layer: ``T_c ρ R_d(μ, r) L̄_b``, the diffuse lobe's directional albedo R_d as the sky light's (:mod:`.sky`), T_c the
fog's transmittance along the camera ray.

What it leaves out, against the reference's ``indirect`` (one interreflection): the specular lobe at the
pixel, and at the cell the angular shape of both lobes (a cell holds their mean over directions);
the light of points farther than ``bounce_distance`` or beyond the outermost cascade; the fog's transmittance
between the two surfaces and its in-scattering of the bounced light; the bounce's own bounce. The cells' points
are those of the LOD each cascade draws, and a cell averages both sides of a surface thinner than itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.camera import CameraFrame
from shared_scene.field import opaque_vector
from shared_scene.layers import AO, INDIRECT
from shared_scene.scene import Scene

from ..sampling import cosine_hemisphere, run_keys, uniform
from ..settings import FrameSettings
from .ao import stratified_directions, trace
from .fog import Medium, light_transmittance
from .shading import from_local, shading_frame
from .sky import Sky, directional_albedo, hemispherical_albedo
from .stage import FrameContext, Output, Stage
from .surface import Surface
from .voxels import CascadePoints, VoxelCascades, _inside, block_cells, cascade_points, cell_index, march_cascades

_m = array_module()
Float, UInt32, UInt64, Int32, Array3f = _m.Float, _m.UInt32, _m.UInt64, _m.Int32, _m.Array3f

PLANE_SIGMA = 0.02  # the bilateral filter's plane-distance scale, as a fraction of the view depth
NORMAL_POWER = 8  # the bilateral filter's normal weight, (n·n')⁺ to this power (a power of 2: repeated squaring)
BLOCK = 8  # the bounce's own rays are stratified over BLOCK × BLOCK pixels
# A cell sums its points' radiance in 64-bit integers, FIXED_POINT per unit, each point's clipped to MAX_RADIANCE:
# an integer sum is the same in any order of the atomics, so one seed gives the same bits.
FIXED_POINT = float(1 << 20)
MAX_RADIANCE = 1e6
# Beyond ao_distance the march steps the cells of this cascade or coarser ones: on the default scene the indirect
# layer's mean is the same to 0.1 % as from cascade 0 on, and the march 30 % faster (from cascade 2 on: +6 %).
FAR_FINEST = 1


@dataclass(frozen=True)
class RadianceCascades:
    """Per cell of the radiance cascades (module docstring), cascade-major, x fastest: the mean radiance of its
    points (Array3f) and their count (Float); each cascade's low corner ``lo`` (C, 3) and cell ``cell`` (C,)."""

    radiance: object
    count: object
    lo: np.ndarray
    cell: np.ndarray
    size: int

    def march(self, x, n, d, t_start, t_end, hit, at, lift: float):
        """(blocked, where) of each ray as :meth:`.voxels.VoxelCascades.march` over these cells, a cell a step,
        lifted ``lift`` cells along n: the first cell with points of the finest cascade from :data:`FAR_FINEST` on
        that holds the sample blocks it, and :meth:`at` reads the light back at ``where``."""

        def occupied(index, inside):
            return dr.gather(Float, self.count, index, inside) > 0.0

        first = min(FAR_FINEST, len(self.cell) - 1)
        grid = (self.lo, self.cell, self.size, occupied)
        return march_cascades(*grid, x, n, d, t_start, t_end, hit, at, step=1.0, lift=lift, first=first)

    def at(self, p):
        """The radiance of the finest cascade's cell holding each point p that has points, 0 where none has."""
        out = dr.zeros(Array3f, dr.width(p))
        for c in reversed(range(len(self.cell))):
            g = (p - opaque_vector(self.lo[c])) / dr.opaque(Float, float(self.cell[c]))
            on = _inside(g, self.size)
            index = cell_index(UInt32(c), _m.Array3i(dr.floor(g)), self.size)
            filled = on & (dr.gather(Float, self.count, index, on) > 0.0)
            out = dr.select(filled, dr.gather(Array3f, self.radiance, index, filled), out)
        return out


def point_radiance(marked: CascadePoints, ctx: FrameContext, occupancy: VoxelCascades):
    """L_p of every point the radiance cascades are built from (module docstring)."""
    scene, s = ctx.scene, ctx.settings
    p, n, albedo, roughness = marked.position, marked.normal, marked.albedo, marked.roughness
    eye = CameraFrame.of(scene.camera)
    depth = dr.dot(p - opaque_vector(eye.position), opaque_vector(eye.forward))
    maps = ctx.products.get("shadow.maps") or {}
    out = dr.zeros(Array3f, marked.count)
    for k, light in enumerate(scene.lights):
        towards, received = light.incident(p)
        mu = dr.maximum(dr.dot(n, towards), 0.0)
        r_d, r_s = directional_albedo(mu, roughness)
        value = received * (mu / math.pi) * (albedo * r_d + r_s)
        if k in maps:
            value *= maps[k].lit(p, n, depth, s.shadow_bias)
        if ctx.medium is not None:
            value *= light_transmittance(ctx.medium, light, p, towards)
        out += value
    sky: Sky | None = ctx.sky
    if sky is not None and sky.emits:
        open_ = dr.select(_sky_blocked(marked, occupancy, s, ctx.seed, ctx.frame), 0.0, 1.0)
        mean_d, mean_s = hemispherical_albedo(roughness)
        out += (albedo * mean_d + mean_s) * sky.specular(n, dr.full(Float, 1.0, marked.count)) * open_
    return out


def _sky_blocked(marked: CascadePoints, occupancy: VoxelCascades, s: FrameSettings, seed: int, frame: int):
    """O_p's ray: one cosine-distributed direction per point, marched through the occupancy cascades."""
    lane = dr.arange(UInt32, marked.count)
    keys = run_keys(seed, frame)
    local = cosine_hemisphere(uniform(*keys, 0xB0D1, lane), uniform(*keys, 0xB0D2, lane))
    d = from_local(local, *shading_frame(marked.normal), marked.normal)
    reach = dr.opaque(Float, s.ao_distance)
    return occupancy.blocked(marked.position, marked.normal, d, 0.0, reach, lift=s.ao_lift)


def radiance_cascades(ctx: FrameContext, occupancy: VoxelCascades) -> RadianceCascades:
    """The radiance cascades of this frame (module docstring) on the grid of the ``occupancy`` cascades."""
    size = ctx.settings.bounce_cascade_size
    cell = occupancy.voxel * (occupancy.size / size)
    cells = len(cell) * size**3
    total, count = [dr.zeros(UInt64, cells) for _ in range(3)], dr.zeros(UInt32, cells)
    marked = cascade_points(ctx.points, ctx.scene, occupancy.lo, cell, size, ctx.time)
    if marked is not None:
        radiance = point_radiance(marked, ctx, occupancy)
        fixed = [UInt64(dr.clip(c, 0.0, MAX_RADIANCE) * FIXED_POINT + 0.5) for c in radiance]
        dr.eval(fixed)
        for index, on in block_cells(marked, occupancy.lo, cell, size):
            for channel, value in zip(total, fixed, strict=True):
                dr.scatter_reduce(dr.ReduceOp.Add, channel, value, index, on)
            dr.scatter_reduce(dr.ReduceOp.Add, count, 1, index, on)
    mean = Array3f(*(Float(channel) for channel in total)) / (FIXED_POINT * dr.maximum(Float(count), 1.0))
    out = RadianceCascades(mean, Float(count), occupancy.lo, cell, size)
    dr.eval(out.radiance, out.count)
    return out


def gathered(ctx: FrameContext, cells: RadianceCascades, occupancy: VoxelCascades):
    """L̄_b per covered pixel (module docstring, Gather)."""
    s, surface, occlusion = ctx.settings, ctx.surface, ctx.products[AO]
    if s.bounce_rays == 0:
        rays = occlusion.rays
        k, d, hit, at, n = rays.k, rays.d, rays.hit, rays.at, rays.rays
    else:
        n = s.bounce_rays
        k, d, jitter = stratified_directions(surface, n, ctx.seed, ctx.frame, block=BLOCK, salt=0xB0)
        hit, at = trace(surface, occlusion.view, s, occupancy, k, d, jitter)
    if s.bounce_distance > s.ao_distance:
        x, normal = dr.gather(Array3f, surface.p, k), dr.gather(Array3f, surface.n, k)
        reach, beyond = (dr.opaque(Float, v) for v in (s.ao_distance, s.bounce_distance))
        hit, at = cells.march(x, normal, d, reach, beyond, hit, at, lift=s.ao_lift * cells.size / occupancy.size)
    light = dr.select(hit, cells.at(at), 0.0)
    return dr.block_sum(light, n) / n


def bilateral(values, surface: Surface, radius: int):
    """``values`` (Array3f per covered pixel) averaged over each pixel's (2r + 1)² window of covered pixels with
    the plane-distance and normal weights of the module docstring, separably: along the rows, then along the
    columns of the first pass's result (2 (2r + 1) taps instead of (2r + 1)²; Pham and van Vliet 2005)."""
    normal, position = surface.image(surface.n), surface.position_image
    rows = _bilateral_pass(values, surface, normal, position, radius, (1, 0))
    dr.eval(rows)
    return _bilateral_pass(rows, surface, normal, position, radius, (0, 1))


def _bilateral_pass(values, surface: Surface, normal, position, radius: int, axis: tuple[int, int]):
    """One pass of :func:`bilateral` along ``axis`` (a unit pixel step): the 2r + 1 taps at multiples of it. An
    uncovered pixel's normal image is 0, so its weight is."""
    h, w = surface.shape
    image = surface.image(values)
    x, y = Int32(surface.pixel % w), Int32(surface.pixel // w)
    sigma = PLANE_SIGMA * surface.z
    total, weight = dr.zeros(Array3f, surface.count), dr.zeros(Float, surface.count)
    for t in range(-radius, radius + 1):
        xs, ys = x + t * axis[0], y + t * axis[1]
        on = (xs >= 0) & (ys >= 0) & (xs < w) & (ys < h)
        q = UInt32(dr.select(on, ys * w + xs, 0))
        plane = dr.dot(surface.n, dr.gather(Array3f, position, q, on) - surface.p) / sigma
        facing = dr.maximum(dr.dot(surface.n, dr.gather(Array3f, normal, q, on)), 0.0)
        for _ in range(NORMAL_POWER.bit_length() - 1):
            facing *= facing
        wq = dr.select(on, dr.exp(-plane * plane) * facing, 0.0)
        total += wq * dr.gather(Array3f, image, q, on)
        weight += wq
    return total / dr.maximum(weight, 1e-12)


def bounce_light(ctx: FrameContext, occupancy: VoxelCascades):
    """The ``indirect`` layer's value at each covered pixel (module docstring)."""
    s, surface = ctx.settings, ctx.surface
    cells = radiance_cascades(ctx, occupancy)
    light = gathered(ctx, cells, occupancy)
    if s.bounce_filter > 0:
        dr.eval(light)
        light = bilateral(light, surface, s.bounce_filter)
    eye = opaque_vector(ctx.scene.camera.position)
    v = dr.normalize(eye - surface.p)
    r_d, _ = directional_albedo(dr.maximum(dr.dot(surface.n, v), 0.0), surface.roughness)
    value = surface.albedo * r_d * light
    medium: Medium | None = ctx.medium
    if medium is not None:
        view = surface.p - eye
        value *= medium.transmittance(eye, dr.normalize(view), dr.norm(view))
    return value


class BounceStage(Stage):
    """The ``indirect`` layer, added to the radiance: where the AO rays were traced (they, or the bounce's own
    rays, gather it) and the occupancy cascades built."""

    name, timer = INDIRECT, "bounce"

    def layers(self, scene: Scene) -> tuple[str, ...]:
        return (INDIRECT,)

    def enabled(self, ctx: FrameContext) -> bool:
        return ctx.settings.bounce and AO in ctx.products and "ao.voxels" in ctx.products

    def run(self, ctx: FrameContext) -> Output:
        surface = ctx.surface
        image = dr.zeros(Array3f, surface.shape[0] * surface.shape[1])
        if ctx.drawn:
            image = surface.image(bounce_light(ctx, ctx.products["ao.voxels"]))
        dr.eval(image)
        return Output({INDIRECT: image}, image)

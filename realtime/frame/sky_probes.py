"""The sky's light in the fog: a grid of probes, each holding the L1 spherical harmonics of the sky it sees, built
every frame by marching the voxel cascades (:mod:`.voxels`), for the fog's in-scattering of the environment
(:func:`.fog.sky_scattering`).

Grid. P³ probes at the cell centres of the fog's region: its box, or with fog everywhere the scene's box. The probe
at x sends M rays along a spherical Fibonacci set (``z_k = 1 − (2k + 1) / M``, ``φ_k = 2π k / Φ``) turned by a
random rotation per seed and frame, so TAA averages the set's own error. Ray k gathers ``L(ω_k) T(x, ω_k) V(x, ω_k)``:
the sky's radiance, the fog's transmittance towards it (:func:`.fog.to_infinity`), and 0 when the ray meets a set
voxel before it leaves the scene's box, sampled every voxel (no normal offset: a probe is not on a surface). Its
projection on the real spherical harmonics of bands 0 and 1 is ``c_lm = (4π / M) Σ_k L_k Y_lm(ω_k)``, with
``Y_00 = ½ √(1/π)`` and ``(Y_1,−1, Y_10, Y_11) = √(3 / 4π) (y, z, x)``.

Lookup. For a camera ray along d, the phase-weighted light at x is, by Funk–Hecke with Henyey–Greenstein's band
weights λ_l = g^l, ``∫ p(d·ω) L(ω) dω = c_00 Y_00 + g Σ_m c_1m Y_1m(d)``, read from one probe: the nearest to x
after a uniform jitter of ± half a cell per axis, whose expectation is the trilinear interpolation of the probes.

What it leaves out: the sky's angular detail beyond band 1 (HG weighs band l by g^l: 0.09 at l = 2 for g = 0.3),
visibility that changes within a cell, and occluders thinner than the cascades' voxels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import opaque_vector
from shared_scene.fog import box_span

from ..sampling import mix
from .cascades import scene_box
from .fog import Medium, to_infinity
from .sky import Sky
from .stage import FrameContext, Output, Stage
from .voxels import VoxelCascades

_m = array_module()
Float, UInt32, Int32, Array3f = _m.Float, _m.UInt32, _m.Int32, _m.Array3f

Y0 = 0.5 * math.sqrt(1.0 / math.pi)
Y1 = math.sqrt(3.0 / (4.0 * math.pi))
GOLDEN = (1.0 + math.sqrt(5.0)) / 2.0
PROBE_STEP = 1.0  # a probe ray's march step, in voxels of the cascade that holds the sample


@dataclass(frozen=True)
class SkyProbes:
    """The probe grid: its box ``lo``, ``hi`` (numpy (3,)), P probes a side, and per probe (x fastest) the SH
    coefficients ``c00`` and ``c1`` = (c_1,−1, c_10, c_11), each an Array3f (RGB)."""

    lo: np.ndarray
    hi: np.ndarray
    count: int
    c00: object
    c1: tuple

    def light(self, x, d, g: float, u):
        """∫ p(d·ω) L(ω) dω at points x for camera rays along d (module docstring), the probe picked with the
        uniforms ``u`` (Array3f)."""
        p = self.count
        lo, cell = opaque_vector(self.lo), opaque_vector((self.hi - self.lo) / p)
        g_ = (x - lo) / cell - 0.5 + (u - 0.5)
        i = _m.Array3i(dr.clip(dr.round(g_), 0, p - 1))
        index = (UInt32(i.z) * p + UInt32(i.y)) * p + UInt32(i.x)
        c00 = dr.gather(Array3f, self.c00, index)
        c1 = [dr.gather(Array3f, c, index) for c in self.c1]
        return c00 * Y0 + (g * Y1) * (c1[0] * d.y + c1[1] * d.z + c1[2] * d.x)


def probe_region(scene, medium: Medium, t: float) -> tuple[np.ndarray, np.ndarray]:
    """The box the probes fill: the fog's box, or the scene's with fog everywhere."""
    return medium.box if medium.box is not None else scene_box(scene, t)


def random_rotation(seed: int, frame: int) -> np.ndarray:
    """A uniformly random rotation (3, 3) from (seed, frame) (Shoemake's unit quaternion)."""
    u = [mix(seed, frame, 0x5B0E, k) / 2**32 for k in range(3)]
    a, b = math.sqrt(1.0 - u[0]), math.sqrt(u[0])
    w, x, y, z = (a * math.sin(2 * math.pi * u[1]), a * math.cos(2 * math.pi * u[1]),
                  b * math.sin(2 * math.pi * u[2]), b * math.cos(2 * math.pi * u[2]))  # fmt: skip
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def sky_probes(scene, medium: Medium, sky: Sky, cascades: VoxelCascades | None, settings, seed: int, frame: int):
    """The probes of one frame, ``fog_sky_probes`` a side, ``fog_sky_rays`` rays each (module docstring);
    ``cascades`` None: nothing occludes the sky."""
    count, rays = settings.fog_sky_probes, settings.fog_sky_rays
    t = frame * settings.frame_dt
    lo, hi = (np.asarray(v, dtype=np.float64) for v in probe_region(scene, medium, t))
    lane = dr.arange(UInt32, count**3 * rays)
    probe, k = lane // rays, lane % rays
    cell = opaque_vector((hi - lo) / count)
    grid = Array3f(Float(probe % count), Float(probe // count % count), Float(probe // count**2))
    x = opaque_vector(lo) + (grid + 0.5) * cell
    z = 1.0 - (2.0 * Float(k) + 1.0) / rays
    sn, cs = dr.sincos(2.0 * math.pi * Float(k) / GOLDEN)
    r = dr.safe_sqrt(1.0 - z * z)
    local = Array3f(r * cs, r * sn, z)
    turn = [opaque_vector(row) for row in random_rotation(seed, frame)]
    d = Array3f(dr.dot(turn[0], local), dr.dot(turn[1], local), dr.dot(turn[2], local))
    value = sky.radiance(d) * to_infinity(medium, x, d)
    if cascades is not None:
        _, far = box_span(x, d, dr.inf, *(opaque_vector(v) for v in scene_box(scene, t)))
        blocked = cascades.blocked(x, dr.zeros(Array3f, dr.width(x)), d, 0.0, far, step=PROBE_STEP)
        value = dr.select(blocked, 0.0, value)
    weight = 4.0 * math.pi / rays
    c00 = dr.block_sum(value * (weight * Y0), rays)
    c1 = tuple(dr.block_sum(value * (weight * Y1) * axis, rays) for axis in (d.y, d.z, d.x))
    dr.eval(c00, *c1)
    return SkyProbes(lo, hi, count, c00, c1)


class SkyProbeStage(Stage):
    """The sky probes of the fog, where the environment emits into it."""

    name = timer = "fog.sky_probes"

    def enabled(self, ctx: FrameContext) -> bool:
        lit = ctx.settings.lighting and ctx.sky is not None
        return lit and ctx.sky.emits and ctx.medium is not None

    def run(self, ctx: FrameContext) -> Output:
        cascades = ctx.products.get("ao.voxels")
        probes = sky_probes(ctx.scene, ctx.medium, ctx.sky, cascades, ctx.settings, ctx.seed, ctx.frame)
        return Output(products=probes)

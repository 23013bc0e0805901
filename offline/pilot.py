"""The pilot of a reference set: what each pass costs and how noisy each stage is per sample, before the first pass,
and from it the one-bounce pass's sample count.

Two 1-spp passes of the radiance and two of the one-bounce pass (:mod:`offline.one_bounce`), each pair with two
seeds no reference pass uses; the second pass of each pair, after its kernels compiled, is timed. For two
independent one-sample estimates a and b of a pixel, ``E[(a − b)² / 2] = σ²``, the variance of one sample. A
stage's per-sample variance ``V_s`` is that mean over the pixels it covers, ``C_s`` (those either pass gives a
non-zero value; AO: those a camera ray hits), over the three channels, and its noise floor after N samples a pixel
(spp × seeds), the rms standard error of its mean there, is ``sqrt(V_s / N)``; the radiance's over the same
pixels, ``V_R(C_s)``, is what it is held to: a stage covering a tenth of the frame is compared where it is, not
with the sky's noiseless pixels.

The one-bounce pass's count: the least ``spp_b`` whose floor is at most the radiance's on every light stage's
pixels (``direct.<e>``, ``fog``, ``indirect``): ``spp_b = ⌈spp · max_s V_s / V_R(C_s)⌉``, at least 1 (``spp``
without a light stage). AO is not in the radiance's units: its floor at that count is reported, not matched.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import mitsuba as mi
import numpy as np

from shared_scene.errors import ClaybenchError
from shared_scene.layers import AO, RADIANCE
from shared_scene.scene import Scene

from .one_bounce import render_one_bounce
from .render import spp_passes
from .settings import ReferenceSettings

PILOT_SEEDS = (0x7FFFFFFF, 0x7FFFFFFE)  # the pilot's two passes: seeds no reference pass uses


@dataclass(frozen=True)
class Noise:
    """A stage's per-sample variance over the pixels it covers, and the radiance's over the same pixels."""

    stage: float
    radiance: float


@dataclass(frozen=True)
class RenderPlan:
    """What a reference set will cost and how noisy each stage will be: ``settings`` with the one-bounce count the
    set renders (``chosen`` from the pilot, or given), the radiance in ``passes`` calls of ``mi.render``, over
    ``pixels`` pixels, at the measured rates (samples a pixel per second); ``variance`` each stage's :class:`Noise`
    per sample and ``floors`` its expected noise floor at these counts beside the radiance's on its pixels (module
    docstring)."""

    settings: ReferenceSettings
    chosen: bool
    pixels: int
    passes: int
    radiance_rate: float
    one_bounce_rate: float
    variance: dict[str, Noise] = field(default_factory=dict)

    @property
    def paths(self) -> int:
        """Camera paths of both passes."""
        s = self.settings
        return s.seeds * self.pixels * (s.spp + s.one_bounce_spp)

    @property
    def seconds(self) -> float:
        s = self.settings
        return s.seeds * self.pixels * (s.spp / self.radiance_rate + s.one_bounce_spp / self.one_bounce_rate)

    @property
    def paths_per_second(self) -> float:
        return self.paths / max(self.seconds, 1e-12)

    @property
    def floors(self) -> dict[str, Noise]:
        """Each stage's expected noise floor, ``sqrt(V / (spp · seeds))`` at its own count, and the radiance's on its
        pixels."""
        s = self.settings
        return {
            name: Noise(math.sqrt(v.stage / (s.stage_spp(name) * s.seeds)), math.sqrt(v.radiance / (s.spp * s.seeds)))
            for name, v in self.variance.items()
        }

    def require_within(self, max_hours: float | None) -> None:
        """Refuse a plan estimated above ``max_hours`` (None: no limit), before its first pass."""
        if max_hours is not None and self.seconds > 3600.0 * max_hours:
            raise ClaybenchError(
                f"the reference would take about {self.seconds / 3600:.1f} h ({self.paths:.3g} paths at "
                f"{self.paths_per_second:.3g}/s), above --max-hours {max_hours:g}: lower --spp, --one-bounce-spp, "
                "--seeds or --scale, or raise --max-hours"
            )


def squared_difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(a − b)² / 2`` of two one-sample images (H, W[, 3]), over the channels: each pixel's σ² estimate."""
    a, b = (np.asarray(x, dtype=np.float64) for x in (a, b))
    d = (a - b) ** 2 / 2.0
    return d.mean(-1) if d.ndim == 3 else d


def covered_by(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The pixels either one-sample image gives a non-zero value (H, W)."""
    either = (np.asarray(a) != 0) | (np.asarray(b) != 0)
    return either.any(-1) if either.ndim == 3 else either


def noise(stage: np.ndarray, radiance: np.ndarray, covered: np.ndarray) -> Noise:
    """The :class:`Noise` of per-pixel σ² maps over ``covered`` (zeros where it holds no pixel)."""
    if not covered.any():
        return Noise(0.0, 0.0)
    return Noise(float(stage[covered].mean()), float(radiance[covered].mean()))


def one_bounce_count(spp: int, variance: dict[str, Noise]) -> int:
    """The least one-bounce count that puts every light stage's floor at most the radiance's on its pixels (module
    docstring)."""
    ratios = [v.stage / v.radiance for s, v in variance.items() if s not in (RADIANCE, AO) and v.radiance > 0.0]
    return max(1, math.ceil(spp * max(ratios))) if ratios else spp


def measure(
    mi_scene: mi.Scene, surfaces: mi.Scene, scene: Scene, settings: ReferenceSettings, brushes=()
) -> RenderPlan:
    """The pilot (module docstring) of the radiance through ``mi_scene`` and of the one-bounce pass of ``scene``
    through ``surfaces`` (with the splats' ``brushes``), and the plan of ``settings``, its one-bounce count chosen
    from the pilot where 0."""
    w, h = (int(v) for v in mi_scene.sensors()[0].film().crop_size())
    images, bounces = [], []
    for seed in PILOT_SEEDS:
        start = time.perf_counter()
        images.append(np.asarray(mi.render(mi_scene, spp=1, seed=seed)))
        radiance_s = time.perf_counter() - start
    for seed in PILOT_SEEDS:
        start = time.perf_counter()
        bounces.append(render_one_bounce(surfaces, scene, 1, settings.ao_distance, seed, brushes))
        one_bounce_s = time.perf_counter() - start
    radiance = squared_difference(*images)
    variance = {RADIANCE: noise(radiance, radiance, covered_by(*images))}
    first, second = (b.stages() for b in bounces)
    for name, a in first.items():
        variance[name] = noise(squared_difference(a, second[name]), radiance, covered_by(a, second[name]))
    hit = (bounces[0].aovs.coverage > 0) | (bounces[1].aovs.coverage > 0)
    variance[AO] = noise(squared_difference(bounces[0].ao, bounces[1].ao), radiance, hit)
    chosen = settings.one_bounce_spp == 0
    if chosen:
        settings = settings.replace(one_bounce_spp=one_bounce_count(settings.spp, variance))
    passes = settings.seeds * len(spp_passes(w * h, settings.spp))
    rates = (w * h / max(radiance_s, 1e-6), w * h / max(one_bounce_s, 1e-6))
    return RenderPlan(settings, chosen, w * h, passes, *rates, variance)

"""The pilot of a reference set: what each pass costs and how noisy each stage is per sample, before the first pass,
and from it the one-bounce pass's sample count.

Two 1-spp passes of the radiance and two of the one-bounce pass (:mod:`offline.one_bounce`), each pair with two
seeds no reference pass uses; the second pass of each pair, after its kernels compiled, is timed. For two
independent one-sample estimates a and b of a pixel, ``E[(a − b)² / 2] = σ²``, the variance of one sample; a
stage's per-sample variance ``V`` is that mean over the pixels it covers (those either pass gives a non-zero value,
over the three channels), and its noise floor after N samples a pixel (spp × seeds), the rms standard error of its
mean, is ``sqrt(V / N)``.

The one-bounce pass's count: the least ``spp_b`` whose floor is at most the radiance's for every light stage s
(``direct.<e>``, ``fog``, ``indirect``): ``spp_b = ⌈spp · max_s V_s / V_radiance⌉`` (at least 1; ``spp`` where the
radiance has no noise). AO is not in the radiance's units: its floor at that count (over the pixels a camera ray
hits) is reported, not matched.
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

PILOT_SEEDS = (0x7FFFFFFF, 0x7FFFFFFE)  # the pilot's two passes: seeds no reference pass uses


@dataclass(frozen=True)
class RenderPlan:
    """What a reference set will cost and how noisy each stage will be: ``seeds`` seeds of ``spp`` radiance samples
    (in ``passes`` calls of ``mi.render``) and ``one_bounce_spp`` samples of the one-bounce pass (``chosen`` from
    the pilot, or given) over ``pixels`` pixels, at the measured rates (samples a pixel per second); ``variance``
    each stage's per-sample variance V and ``floors`` its expected noise floor at these counts (module
    docstring)."""

    seeds: int
    spp: int
    one_bounce_spp: int
    chosen: bool
    pixels: int
    passes: int
    radiance_rate: float
    one_bounce_rate: float
    variance: dict[str, float] = field(default_factory=dict)

    @property
    def paths(self) -> int:
        """Camera paths of both passes."""
        return self.seeds * self.pixels * (self.spp + self.one_bounce_spp)

    @property
    def seconds(self) -> float:
        return self.seeds * self.pixels * (self.spp / self.radiance_rate + self.one_bounce_spp / self.one_bounce_rate)

    @property
    def paths_per_second(self) -> float:
        return self.paths / max(self.seconds, 1e-12)

    def spp_of(self, stage: str) -> int:
        """Samples a pixel of one seed of ``stage``: the radiance's or the one-bounce pass's."""
        return self.spp if stage == RADIANCE else self.one_bounce_spp

    @property
    def floors(self) -> dict[str, float]:
        """Each stage's expected noise floor, ``sqrt(V / (spp · seeds))`` at its own count."""
        return {s: math.sqrt(v / (self.spp_of(s) * self.seeds)) for s, v in self.variance.items()}

    def require_within(self, max_hours: float | None) -> None:
        """Refuse a plan estimated above ``max_hours`` (None: no limit), before its first pass."""
        if max_hours is not None and self.seconds > 3600.0 * max_hours:
            raise ClaybenchError(
                f"the reference would take about {self.seconds / 3600:.1f} h ({self.paths:.3g} paths at "
                f"{self.paths_per_second:.3g}/s), above --max-hours {max_hours:g}: lower --spp, --one-bounce-spp, "
                "--seeds or --scale, or raise --max-hours"
            )


def per_sample_variance(a: np.ndarray, b: np.ndarray, covered: np.ndarray | None = None) -> float:
    """V of two independent one-sample images (H, W[, 3]): the mean of ``(a − b)² / 2`` over the ``covered``
    pixels, by default those either gives a non-zero value (module docstring); 0 where none is."""
    a, b = (np.asarray(x, dtype=np.float64) for x in (a, b))
    if a.ndim == 2:
        a, b = a[..., None], b[..., None]
    if covered is None:
        covered = np.any((a != 0) | (b != 0), axis=-1)
    if not covered.any():
        return 0.0
    return float(np.mean(((a - b) ** 2 / 2.0)[covered]))


def one_bounce_count(spp: int, variance: dict[str, float]) -> int:
    """The least one-bounce count that puts every light stage's floor at most the radiance's (module docstring)."""
    radiance = variance[RADIANCE]
    lights = [v for s, v in variance.items() if s not in (RADIANCE, AO)]
    if radiance <= 0.0:
        return spp
    return max(1, math.ceil(spp * max(lights, default=0.0) / radiance))


def measure(
    mi_scene: mi.Scene, surfaces: mi.Scene, scene: Scene, ao_distance: float, counts: tuple[int, int, int], brushes=()
) -> RenderPlan:
    """The pilot (module docstring) of the radiance through ``mi_scene`` and of the one-bounce pass of ``scene``
    through ``surfaces`` (with the splats' ``brushes``), and the plan of ``counts`` = (seeds, spp, one-bounce spp),
    the last chosen from the pilot where 0."""
    seeds, spp, one_bounce_spp = counts
    w, h = (int(v) for v in mi_scene.sensors()[0].film().crop_size())
    images, passes = [], []
    for seed in PILOT_SEEDS:
        start = time.perf_counter()
        images.append(np.asarray(mi.render(mi_scene, spp=1, seed=seed)))
        radiance_s = time.perf_counter() - start
    for seed in PILOT_SEEDS:
        start = time.perf_counter()
        passes.append(render_one_bounce(surfaces, scene, 1, ao_distance, seed, brushes))
        one_bounce_s = time.perf_counter() - start
    variance = {RADIANCE: per_sample_variance(*images)}
    stages = [p.stages() for p in passes]
    variance.update({name: per_sample_variance(stages[0][name], stages[1][name]) for name in stages[0]})
    hit = (passes[0].aovs.coverage > 0) | (passes[1].aovs.coverage > 0)
    variance[AO] = per_sample_variance(passes[0].ao, passes[1].ao, hit)
    chosen = one_bounce_spp == 0
    count = one_bounce_count(spp, variance) if chosen else one_bounce_spp
    return RenderPlan(
        seeds, spp, count, chosen, w * h, seeds * len(spp_passes(w * h, spp)), w * h / max(radiance_s, 1e-6),
        w * h / max(one_bounce_s, 1e-6), variance,
    )  # fmt: skip

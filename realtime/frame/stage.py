"""The contract of a frame stage: what it declares, what it is given, what it returns.

A frame is an ordered tuple of stages (:data:`realtime.frame.STAGES`) run over one frozen :class:`FrameContext` by
:func:`realtime.frame.driver.run_frame`. A stage declares

- ``name``: the key of its products in later stages' context (``ctx.products[name]``) and, where it adds light
  to the frame, the name of that share (TAA keeps one history per share with ``taa_layers``);
- ``timer``: the :class:`~realtime.stage_times.StageTimes` name its milliseconds are recorded under, and
  ``timers(scene)``, every name it records (a stage timed in parts, one per light say, times them itself);
- ``layers(scene)``: the layers it writes, each named after the reference stage that isolates it
  (:mod:`shared_scene.layers`), the names the EXR planes, the scores and the reports use;
- ``enabled(ctx)``: whether it runs for these settings and this scene;
- ``run(ctx) -> Output``: its layers (device images over the H·W pixels: Array3f, or a Float plane), its share of
  the radiance, and its products for the stages after it.

A new stage is one module defining its stage, one entry in ``STAGES`` and its settings fields.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING

import drjit as dr

from shared_scene.layers import RADIANCE

if TYPE_CHECKING:  # the stage modules import this one
    from shared_scene.scene import Scene

    from ..gbuffer import GBuffer
    from ..settings import FrameSettings
    from ..splat import SplatScene
    from ..stage_times import StageTimes
    from .surface import Surface


@dataclass(frozen=True)
class FrameContext:
    """One run of one frame, as the stages see it: the scene at the frame's instant, its settings, the run's seed,
    the frame index, the points splatted, the gbuffer and its covered pixels (``surface``: None with lighting off),
    the fog (``medium``: None without fog or with it off), the environment's light (``sky``: None with AO off), the
    run's TAA history (``state``: None outside a sequence), the clock, and what the stages so far made:
    ``products`` by stage name, ``layers`` by layer name (``radiance``: the sum of the ``shares`` so far)."""

    scene: Scene
    settings: FrameSettings
    seed: int
    frame: int
    points: SplatScene
    gbuffer: GBuffer
    surface: Surface | None
    medium: object | None  # a .fog.Medium (the stages' modules import this one: no import back)
    sky: object | None  # a .sky.Sky
    times: StageTimes
    state: object | None = None
    products: Mapping[str, object] = field(default_factory=lambda: MappingProxyType({}))
    layers: Mapping[str, object] = field(default_factory=lambda: MappingProxyType({}))
    shares: Mapping[str, object] = field(default_factory=lambda: MappingProxyType({}))

    @property
    def time(self) -> float:
        """The frame's instant, ``frame · frame_dt``."""
        return self.frame * self.settings.frame_dt

    @property
    def drawn(self) -> bool:
        """Whether any pixel is covered (with lighting on)."""
        return self.surface is not None and self.surface.count > 0

    def after(self, name: str, out: Output) -> FrameContext:
        """This context with stage ``name``'s output added, its share to the radiance (evaluated)."""
        layers, shares = dict(self.layers), dict(self.shares)
        layers.update(out.layers)
        if out.share is not None:
            shares[name] = out.share
            layers[RADIANCE] = out.share if RADIANCE not in layers else layers[RADIANCE] + out.share
            dr.eval(layers[RADIANCE])
        return dataclasses.replace(
            self,
            products=MappingProxyType({**self.products, name: out.products}),
            layers=MappingProxyType(layers),
            shares=MappingProxyType(shares),
        )


@dataclass(frozen=True)
class Output:
    """What a stage returns: its ``layers`` (name → device image), its ``share`` of the radiance (an Array3f image,
    the sum of its light layers; None: it adds no light) and its ``products`` for later stages."""

    layers: dict = field(default_factory=dict)
    share: object | None = None
    products: object | None = None


class Stage(ABC):
    """The base of a frame stage (module docstring): one timer, no layers, enabled with lighting."""

    name: str
    timer: str

    def timers(self, scene: Scene) -> tuple[str, ...]:
        return (self.timer,)

    def layers(self, scene: Scene) -> tuple[str, ...]:
        return ()

    def enabled(self, ctx: FrameContext) -> bool:
        return ctx.settings.lighting

    @abstractmethod
    def run(self, ctx: FrameContext) -> Output:
        """The stage's work on ``ctx`` (module docstring)."""

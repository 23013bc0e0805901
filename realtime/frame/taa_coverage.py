"""The gbuffer's coverage resolved by TAA, for the scores of stochastic transparency over frames: the plane
``c(p) = 1`` where pixel p is covered, 0 where empty, resolved as one more layer of the frame's TAA
(:func:`.taa.resolve_layer`: the frame's own reprojection, validation and blend, its history its own), so that
a loose model's coverage, which each frame draws with probability ``max α`` (:mod:`realtime.loose`), and every
silhouette's, which the jitter moves, converge as TAA averages them. ``comparisons.temporal`` scores it against
the reference's coverage (the fraction of each pixel's rays the surfaces stop). With ``taa = "off"`` the plane
passes unchanged.

A stage of its own, timed apart (``taa_coverage``), so that TAA's own time is the frame's; it runs only with
``taa_coverage`` (a scored sequence turns it on).
"""

from __future__ import annotations

import drjit as dr
import numpy as np

from shared_scene.backend import array_module

from .stage import FrameContext, Output, Stage
from .taa import pack, resolve_layer

_m = array_module()
Float, UInt32, Array3f = _m.Float, _m.UInt32, _m.Array3f

COVERAGE = "coverage"  # the name of its history among the run's TAA histories


class CoverageStage(Stage):
    """The resolved coverage (module docstring): products, a Float plane over the frame's H·W pixels."""

    name = timer = "taa_coverage"

    def enabled(self, ctx: FrameContext) -> bool:
        return ctx.state is not None and ctx.settings.taa_coverage

    def run(self, ctx: FrameContext) -> Output:
        h, w = ctx.gbuffer.shape
        device = ctx.gbuffer.device
        if device is None:
            plane = Float(ctx.gbuffer.coverage.reshape(-1).astype(np.float32))
        else:
            plane = dr.zeros(Float, w * h)
            if dr.width(device["pixel"]):
                dr.scatter(plane, Float(1.0), device["pixel"])
            dr.eval(plane)  # its scatter apart from the gathers of the resolve, which read it
        if ctx.settings.taa == "off":
            return Output(products=plane)
        _, reprojection = ctx.products["taa"]
        history = resolve_layer(
            pack(Array3f(plane, plane, plane)), ctx.state.histories.get(COVERAGE), reprojection, ctx.state.geometry,
            ctx.settings,
        )  # fmt: skip
        ctx.state.histories[COVERAGE] = history
        resolved = dr.gather(Float, history.colour, dr.arange(UInt32, w * h) * 4)
        dr.eval(resolved, history.colour, history.moments)
        return Output(products=resolved)

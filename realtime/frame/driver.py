"""One run of one frame: the main view's gbuffer (the splat, or the bricks: ``FrameSettings.geometry``), its
covered pixels, then every enabled stage in order (:mod:`realtime.frame.stage`), each timed from a synchronised
start to a synchronised end.

Every light must implement :class:`shared_scene.lights.Light` (else a named error before any work).
``render_frames`` runs it once per seed; ``render_sequence`` once per seed and frame, with the run's TAA history.
A stage declaring one timer is timed whole; one declaring several times its parts itself, and a part it did not
declare is an error (so a renamed stage cannot report 0 ms).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from shared_scene.errors import ClaybenchError
from shared_scene.lights import Category, require_implemented
from shared_scene.scene import Scene

from ..bricks.engine import draw_bricks
from ..gbuffer import GBuffer
from ..settings import FrameSettings
from ..splat import SplatScene, splat
from ..stage_times import StageTimes
from . import SPLAT, STAGES, SURFACE
from .fog import Medium
from .sky import Sky
from .stage import FrameContext, Stage
from .surface import Surface

LIGHT_CATEGORIES = (Category.DIRECTIONAL, Category.LOCAL)  # of Scene.lights; the environment is Scene.environment


@dataclass(frozen=True)
class FrameRun:
    """A run's gbuffer (on the device), its layers (name → device image over the H·W pixels; ``radiance`` the sum
    of the stages' ``shares``), every stage's products by name, and the milliseconds of each timer."""

    gbuffer: GBuffer
    layers: dict
    shares: tuple[str, ...]
    products: Mapping[str, object]
    timing_ms: dict[str, float]


def run_frame(
    points: SplatScene,
    scene: Scene,
    settings: FrameSettings,
    seed: int,
    frame: int,
    *,
    medium: Medium | None = None,
    sky: Sky | None = None,
    state=None,
    stages: tuple[Stage, ...] = STAGES,
) -> FrameRun:
    """Frame ``frame`` of ``scene`` (already at its instant) splatted from ``points`` with ``seed``, then lit by
    ``stages`` in ``medium`` and under ``sky`` (:class:`FrameContext`), carrying TAA's ``state`` where given."""
    for k, light in enumerate(scene.lights):
        require_implemented(light, k, "the realtime frame", "category", LIGHT_CATEGORIES)
    times = StageTimes()
    with times(SPLAT):
        gbuffer = draw(points, scene, settings, seed, frame)
    surface = None
    if settings.lighting:
        with times(SURFACE):
            surface = Surface.of(gbuffer)
    ctx = FrameContext(scene, settings, seed, frame, points, gbuffer, surface, medium, sky, times, state)
    for stage in stages:
        if stage.enabled(ctx):
            ctx = _timed(stage, ctx)
    return FrameRun(gbuffer, dict(ctx.layers), tuple(ctx.shares), ctx.products, times.ms)


def draw(points: SplatScene, scene: Scene, settings: FrameSettings, seed: int, frame: int) -> GBuffer:
    """The main view's gbuffer from the geometry path ``settings.geometry`` names: the point splatter, or the brick
    engine (whose bricks ``points`` must carry: built with ``bricks``)."""
    if settings.geometry == "splat":
        return splat(points, scene, settings, seed, frame)
    loose = [m.name for m in scene.models if m.style is not None]
    if loose:
        raise ClaybenchError(
            f"FrameSettings.geometry: 'bricks' draws surfaces, and model {loose[0]!r} is loose (its style): draw it "
            "with 'splat'"
        )
    if points.bricks is None:
        raise ClaybenchError(
            "FrameSettings.geometry: 'bricks' draws the models' bricks, but these points were built without them "
            "(realtime.lod.build_lods(..., bricks=True))"
        )
    return draw_bricks(points.bricks, scene, settings, seed, frame)


def _timed(stage: Stage, ctx: FrameContext) -> FrameContext:
    """The context after ``stage`` ran on ``ctx`` (its share added to the radiance within its time), timed whole
    under its one timer, or in the parts it declares."""
    declared = stage.timers(ctx.scene)
    if declared == (stage.timer,):
        with ctx.times(stage.timer):
            return ctx.after(stage.name, stage.run(ctx))
    before = set(ctx.times.ms)
    after = ctx.after(stage.name, stage.run(ctx))
    undeclared = sorted(set(ctx.times.ms) - before - set(declared))
    if undeclared:
        raise RuntimeError(f"frame stage {stage.name!r} timed {', '.join(undeclared)}, which it does not declare")
    return after

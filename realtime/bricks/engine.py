"""``bricks``: one frame of the brick engine, cut and cull → march → resolve."""

from __future__ import annotations

import drjit as dr

from shared_scene.backend import array_module
from shared_scene.scene import Scene

from ..gbuffer import GBuffer
from ..settings import FrameSettings
from ..splat.kernel import EMPTY
from ..splat.resolve import empty_gbuffer
from ..splat.scene import InstancePoses
from ..splat.splatter import Clock
from ..splat.view import View
from .atlas import BrickScene
from .march import march, visible_bricks
from .resolve import resolve

_m = array_module()
UInt64 = _m.UInt64


def draw_bricks(
    bricks: BrickScene,
    scene: Scene,
    settings: FrameSettings = FrameSettings(),
    seed: int = 0,
    frame: int = 0,
    profile: bool = False,
) -> GBuffer:
    """The gbuffer of every instance of ``scene`` drawn from its bricks for frame ``frame`` (the
    :mod:`realtime.bricks` docstring). ``stats`` counts the (instance, brick) pairs, the visible ones, the pixels
    marched and the hits written; with ``profile`` each phase's milliseconds (``ms``), synchronised."""
    clock = Clock(profile)
    w, h = scene.camera.resolution
    view = View.of(scene, settings, seed, frame)
    poses = InstancePoses.at(scene, frame * settings.frame_dt)
    visible = visible_bricks(bricks, scene, settings, view, poses)
    clock.lap("cull", visible.brick)
    marched = hits = 0
    if visible.count():
        buffer = dr.full(UInt64, EMPTY, w * h)
        marched, hits = march(bricks, view, poses, visible, buffer, (w, h))
        clock.lap("march", buffer)
        gbuffer = resolve(bricks, view, poses, visible, buffer, (w, h))
        clock.lap("resolve")
    else:
        gbuffer = empty_gbuffer(w, h)
    gbuffer.stats.update(brick_pairs=visible.pairs, visible_bricks=visible.count(), pixels_marched=marched, hits=hits)
    if profile:
        gbuffer.stats["ms"] = clock.ms
    return gbuffer

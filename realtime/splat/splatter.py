"""``splat``: one frame of the compute splatter, culling → splat kernel → gap fill → resolve."""

from __future__ import annotations

import time

import drjit as dr

from shared_scene.backend import array_module
from shared_scene.scene import Scene

from ..gbuffer import GBuffer
from ..settings import FrameSettings
from .cull import visible_clusters
from .kernel import EMPTY, fill_gaps, splat_points
from .resolve import empty_gbuffer, resolve, resolve_depth
from .scene import InstancePoses, SplatScene
from .view import View

_m = array_module()
Float, UInt32, UInt64 = _m.Float, _m.UInt32, _m.UInt64


def splat(
    points: SplatScene,
    scene: Scene,
    settings: FrameSettings = FrameSettings(),
    seed: int = 0,
    frame: int = 0,
    profile: bool = False,
) -> GBuffer:
    """Splat every instance of ``scene`` into a gbuffer for frame ``frame`` (module docstring).

    ``stats`` counts the (instance, group) pairs, the visible groups, their (instance, cluster) pairs, the visible
    ones, the points of their keep windows (``points_visited``), the kept splats and their pixel writes; with
    ``profile`` it also holds each phase's milliseconds (``ms``), each phase synchronised before and after, so the
    phases do not overlap as they otherwise may."""
    clock = Clock(profile)
    w, h = scene.camera.resolution
    view, poses, visible, buffer, counts = _draw(points, scene, settings, seed, frame, clock, caster=False)
    if buffer is None:
        gbuffer = empty_gbuffer(w, h)
    else:
        gbuffer = resolve(points, settings, view, poses, visible, buffer, (w, h))
        clock.lap("resolve")
    kept, writes, visited = (c if isinstance(c, int) else int(c[0]) for c in counts)
    gbuffer.stats.update(
        **visible.counts, visible_clusters=visible.width(), points_visited=visited, splats=kept, writes=writes
    )
    if profile:
        gbuffer.stats["ms"] = clock.ms
    return gbuffer


def splat_depth(points: SplatScene, scene: Scene, settings: FrameSettings, seed: int = 0, frame: int = 0):
    """The depths (a Float of W × H texels, ∞ where nothing is drawn) of ``scene``'s instances seen from its camera,
    a light's: a shadow map, splatted as a caster (module docstring), left on the device."""
    w, h = scene.camera.resolution
    view, poses, visible, buffer, _ = _draw(points, scene, settings, seed, frame, Clock(False), caster=True)
    if buffer is None:
        return dr.full(Float, dr.inf, w * h)
    return resolve_depth(points, settings, view, poses, visible, buffer)


def _draw(points: SplatScene, scene: Scene, settings: FrameSettings, seed: int, frame: int, clock, caster: bool):
    """Cull, splat and fill one view: (view, poses, visible lanes, key buffer, (kept splats, pixel writes, points
    visited)); the buffer None and the counts 0 when no cluster is visible."""
    view = View.of(scene, settings, seed, frame, caster)
    w, h = scene.camera.resolution
    poses = InstancePoses.at(scene, frame * settings.frame_dt)
    visible = visible_clusters(points, scene, settings, view, poses)
    clock.lap("cull", visible.index)
    if not visible.width():
        return view, poses, visible, None, (0, 0, 0)
    buffer = dr.full(UInt64, EMPTY, w * h)
    counts = splat_points(points, settings, view, poses, visible, buffer, (w, h))
    clock.lap("splat", buffer, *counts)
    if settings.fill_gaps:
        buffer = fill_gaps(buffer, view, (w, h))
        clock.lap("fill", buffer)
    return view, poses, visible, buffer, counts


class Clock:
    """Phase timings after ``dr.sync_thread()`` (only when profiling; otherwise it does nothing)."""

    def __init__(self, on: bool):
        self.on, self.ms = on, {}
        if on:
            dr.sync_thread()
            self.start = time.perf_counter()

    def lap(self, name: str, *arrays) -> None:
        if not self.on:
            return
        dr.eval(*arrays)
        dr.sync_thread()
        now = time.perf_counter()
        self.ms[name] = (now - self.start) * 1e3
        self.start = now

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
from .resolve import empty_gbuffer, resolve
from .scene import InstancePoses, SplatScene
from .view import View

_m = array_module()
UInt32, UInt64 = _m.UInt32, _m.UInt64


def splat(
    points: SplatScene,
    scene: Scene,
    settings: FrameSettings = FrameSettings(),
    seed: int = 0,
    frame: int = 0,
    profile: bool = False,
    caster: bool = False,
) -> GBuffer:
    """Splat every instance of ``scene`` into a gbuffer for frame ``frame`` (module docstring); ``caster``: the
    scene's camera is a light's, its splats drawn inside silhouettes.

    ``stats`` counts the (instance, group) pairs, the visible groups, their (instance, cluster) pairs, the visible
    ones, the points they hold (``points_visited``), the kept splats and their pixel writes; with ``profile`` it
    also holds each phase's milliseconds (``ms``), each phase synchronised before and after, so the phases do not
    overlap as they otherwise may."""
    clock = _Clock(profile)
    view = View.of(scene, settings, seed, frame, caster)
    w, h = scene.camera.resolution
    poses = InstancePoses.at(scene, frame * settings.frame_dt)
    visible = visible_clusters(points, scene, settings, view, poses)
    n_visible = visible.width()
    clock.lap("cull", visible.index)
    buffer = dr.full(UInt64, EMPTY, w * h)
    kept = writes = 0
    if n_visible:
        kept, writes = splat_points(points, settings, view, poses, visible, buffer, (w, h))
        clock.lap("splat", buffer, kept, writes)
        kept, writes = int(kept[0]), int(writes[0])
    if settings.fill_gaps and n_visible:
        buffer = fill_gaps(buffer, view, (w, h))
        clock.lap("fill", buffer)
    gbuffer = resolve(points, settings, view, poses, visible, buffer, (w, h)) if n_visible else empty_gbuffer(w, h)
    clock.lap("resolve")
    visited = (
        int(dr.sum(dr.gather(UInt32, points.cluster_count, dr.gather(UInt32, visible.lanes.index, visible.index)))[0])
        if n_visible
        else 0
    )
    gbuffer.stats.update(
        **visible.counts, visible_clusters=n_visible, points_visited=visited, splats=kept, writes=writes
    )
    if profile:
        gbuffer.stats["ms"] = clock.ms
    return gbuffer


class _Clock:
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

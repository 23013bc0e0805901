"""``splat``: one frame of the compute splatter, culling → splat kernel → gap fill → resolve."""

from __future__ import annotations

import time
from dataclasses import dataclass

import drjit as dr

from shared_scene.backend import array_module
from shared_scene.scene import Scene

from ..gbuffer import GBuffer
from ..loose.kernel import Seen, splat_seeds, visible_seeds
from ..settings import FrameSettings
from .cull import Visible, visible_clusters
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
    ones, the points of their keep windows (``points_visited``), the kept splats and their pixel writes, and for
    loose models (:mod:`realtime.loose`) the seeds in view, their mini clouds' samples and those kept; with
    ``profile`` it also holds each phase's milliseconds (``ms``), each phase synchronised before and after, so the
    phases do not overlap as they otherwise may."""
    clock = Clock(profile)
    w, h = scene.camera.resolution
    drawn = _draw(points, scene, settings, seed, frame, clock, caster=False)
    if drawn.buffer is None:
        gbuffer = empty_gbuffer(w, h)
    else:
        gbuffer = resolve(points, settings, drawn.view, drawn.poses, drawn.visible, drawn.buffer, (w, h), drawn.seen)
        clock.lap("resolve")
    kept, writes, visited = (c if isinstance(c, int) else int(c[0]) for c in drawn.counts)
    gbuffer.stats.update(
        **drawn.visible.counts, visible_clusters=drawn.visible.width(), points_visited=visited, splats=kept,
        writes=writes,
    )  # fmt: skip
    if drawn.seen is not None:
        samples, kept = drawn.loose_counts
        gbuffer.stats.update(seed_pairs=drawn.seen.pairs, seeds_seen=drawn.seen.count(), samples=samples, kept=kept)
    if profile:
        gbuffer.stats["ms"] = clock.ms
    return gbuffer


def splat_depth(points: SplatScene, scene: Scene, settings: FrameSettings, seed: int = 0, frame: int = 0):
    """The depths (a Float of W × H texels, ∞ where nothing is drawn) of ``scene``'s instances seen from its camera,
    a light's: a shadow map, splatted as a caster (module docstring), left on the device."""
    w, h = scene.camera.resolution
    drawn = _draw(points, scene, settings, seed, frame, Clock(False), caster=True)
    if drawn.buffer is None:
        return dr.full(Float, dr.inf, w * h)
    return resolve_depth(points, settings, drawn.view, drawn.poses, drawn.visible, drawn.buffer)


@dataclass(frozen=True)
class Drawn:
    """One view cull, splat and filled (:func:`_draw`): the key buffer (None when nothing is in view), the tight
    clusters' lanes and counts (kept splats, pixel writes, points visited), and the loose seeds in view and theirs
    (samples, kept; None without loose models or in a light's view)."""

    view: View
    poses: InstancePoses
    visible: Visible
    buffer: object
    counts: tuple
    seen: Seen | None
    loose_counts: tuple


def _draw(points: SplatScene, scene: Scene, settings: FrameSettings, seed: int, frame: int, clock, caster: bool):
    """Cull, splat and fill one view (:class:`Drawn`). A light's view splats every model's points, the loose ones'
    too (their surface casts the shadows); the camera's draws a loose model's seeds instead (:mod:`realtime.loose`)."""
    view = View.of(scene, settings, seed, frame, caster)
    w, h = scene.camera.resolution
    poses = InstancePoses.at(scene, frame * settings.frame_dt)
    loose = None if caster else points.loose
    visible = visible_clusters(points, scene, settings, view, poses, frozenset(loose.models if loose else ()))
    seen = None if loose is None else visible_seeds(loose, scene, view, poses)
    clock.lap("cull", visible.index)
    if not visible.width() and (seen is None or not seen.count()):
        return Drawn(view, poses, visible, None, (0, 0, 0), seen, (0, 0))
    buffer = dr.full(UInt64, EMPTY, w * h)
    counts = splat_points(points, settings, view, poses, visible, buffer, (w, h)) if visible.width() else (0, 0, 0)
    loose_counts = splat_seeds(loose, view, seen, buffer, (w, h)) if seen is not None and seen.count() else (0, 0)
    clock.lap("splat", buffer)
    if settings.fill_gaps:
        buffer = fill_gaps(buffer, view, (w, h))
        clock.lap("fill", buffer)
    return Drawn(view, poses, visible, buffer, counts, seen, loose_counts)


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

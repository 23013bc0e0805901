"""Temporal antialiasing: each frame's stochastic layers accumulated into a history that follows exact motion.

Motion. A covered pixel shows the world point p of instance i (the gbuffer's position: its ray's hit on the
point's tangent plane). At t − dt it was at ``p' = A_i p + b_i``, the instance's pose at t − dt composed with the
inverse of its pose at t (:class:`RelativeMotion`; p itself where nothing moved), and the pixel's motion vector is
``m = π_t(p) − π_{t−dt}(p')``, π a camera's projection to continuous pixel coordinates (:meth:`View.project`). An
empty pixel sees the sky at infinity: its motion is the camera's turn alone, π of its ray's direction. The vectors
are exact for rigid motion; an animated edit's surface moves with its instance only.

History. Pixel centre c reads the history at ``c − m`` with Catmull-Rom weights over the 4×4 texels around it,
less the corners (``taa_history_filter``; or bilinear over 2×2); its moments and length are read at the nearest
texel; a position off the screen has no history. Images are RGBA, 4 Floats per texel (:func:`pack`), so each tap
is one packet gather.

Validation (``taa``):

- ``clamp``, the seed's colour box: the history is clamped to the min/max box of the current 3×3 neighbourhood in
  YCoCg;
- ``variance``: the history is clipped towards the centre of the box ``μ ± γσ`` of the neighbourhood's YCoCg
  moments (Salvi), γ = ``taa_gamma``;
- ``geometric``: validity comes from geometry. The texel nearest ``c − m``, or one of the 8 around it (searched
  only where the nearest fails, a few per cent of the pixels), must show the same instance
  (``taa_instance_test``), at the depth that p' has in the previous camera within ``taa_depth_tolerance`` pixel
  footprints there divided by ``max(|n·v|, 0.1)``, with a normal agreeing with the current one turned from t to
  t − dt (cosine ≥ ``taa_normal_tolerance``); an empty pixel needs an empty texel. (A neighbour suffices: a
  pixel on a silhouette blends both sides, and so does its history; the sub-pixel jitter moves silhouettes.) The
  texels' depth, instance and normal are packed in one UInt64 each (:func:`surface_key`). An empty pixel with
  :data:`HOLE_NEIGHBOURS` of its 8 neighbours covered is a hole the stochastic splat left (:func:`splat_hole`), and
  keeps a history that shows a surface. Invalid history is dropped. Where the nearest texel itself passes, the history
  is clipped to ``μ ± (γ σ + γ_t σ_t)``, σ_t the pixel's temporal deviation from its accumulated moments (``E[y²] −
  E[y]²`` per YCoCg channel, γ_t = ``taa_temporal_gamma``): a noisy pixel's history is averaged with its noise rather
  than clipped to its neighbours' noise, and a change larger than that noise (a moving shadow) is still clipped. Where
  only a neighbour passes (a silhouette, or a surface just uncovered beside one), the filtered history may hold the
  other side, and it is clipped to ``μ ± γ σ`` as in ``variance``.
- ``taa_depth_reject`` applies the geometric test in the colour modes too.

Blend: ``out = lerp(h, c, α)``. Colour modes: α = ``taa_alpha``, or with ``taa_anti_flicker`` Playdead's
``1 − α = lerp(f_min, f_max, (1 − |y_c − y_h| / max(y_c, y_h, 0.2))²)`` (luma y). Geometric: ``α = max(1/n,
taa_alpha)``, n the frames the pixel's history holds (1 where dropped), so a static pixel averages its first
1/α frames evenly. ``taa_luma_weight`` weighs each side by ``1 / (1 + y)`` (Karis). Without history, out = c.
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import device_array
from shared_scene.layers import RADIANCE
from shared_scene.motion import instance_pose
from shared_scene.scene import Scene

from ..points import octahedral_decode, octahedral_encode
from ..settings import FrameSettings
from ..splat.scene import apply, matrix_rows
from ..splat.view import View
from .stage import FrameContext, Output, Stage

_m = array_module()
Float, UInt32, UInt64, Int32, Bool = _m.Float, _m.UInt32, _m.UInt64, _m.Int32, _m.Bool
Array2f, Array3f, Array4f = _m.Array2f, _m.Array3f, _m.Array4f

FLICKER_LUMA_FLOOR = 0.2  # Playdead's floor of the luma in the anti-flicker difference
HOLE_NEIGHBOURS = 6  # an empty pixel with this many of its 8 neighbours covered is a splat hole (geometric mode)


def to_ycocg(c):
    """``(y, co, cg) = (r/4 + g/2 + b/4, r/2 − b/2, −r/4 + g/2 − b/4)``."""
    return Array3f(0.25 * c.x + 0.5 * c.y + 0.25 * c.z, 0.5 * c.x - 0.5 * c.z, -0.25 * c.x + 0.5 * c.y - 0.25 * c.z)


def from_ycocg(c):
    """The inverse of :func:`to_ycocg`: ``(y + co − cg, y + cg, y − co − cg)``."""
    return Array3f(c.x + c.y - c.z, c.x + c.z, c.x - c.y - c.z)


def fetch(image, index):
    """Texels ``index`` of an RGBA image (a flat Float, 4 per texel: :func:`pack`) as an Array3f of their RGB, in
    one packet gather per lane."""
    texel = dr.gather(Array4f, image, index)
    return Array3f(texel.x, texel.y, texel.z)


def pack(rgb, a=0.0):
    """An Array3f (and a fourth channel) over the pixels as an RGBA image, interleaved 4 Floats per texel."""
    out = dr.empty(Float, 4 * dr.width(rgb))
    dr.scatter(out, Array4f(rgb.x, rgb.y, rgb.z, a), dr.arange(UInt32, dr.width(rgb)))
    return out


@dataclass(frozen=True)
class Geometry:
    """One frame's geometry over all H·W pixels, as TAA sees it: the view it was drawn with, each instance's pose
    (``poses`` (N, 3, 4) float64: ``world = M[:, :3] · x + M[:, 3]`` for a model point x, scale included), and each
    pixel's :func:`surface_key` (depth, instance, normal; the depth ∞ where empty). A pixel's world point is
    ``o + z · r``, r its ray through the frame's jittered sample position (:meth:`View.pixel_ray`): the gbuffer's
    position, rebuilt where it is needed."""

    view: View
    poses: np.ndarray
    surface: object

    @classmethod
    def of(cls, gbuffer, view: View, scene: Scene, t: float = 0.0) -> Geometry:
        """The full-frame geometry of a gbuffer (fresh from the resolve, or its images read back), its instances
        posed at ``t``."""
        h, w = gbuffer.shape
        surface = dr.full(UInt64, EMPTY_SURFACE, h * w)
        device = gbuffer.device or _covered(gbuffer)
        if dr.width(device["pixel"]):
            key = surface_key(device["depth"], device["instance"], device["normal"])
            dr.scatter(surface, key, device["pixel"])
        dr.eval(surface)
        poses = np.array([_affine(instance_pose(inst, t)) for inst in scene.instances])
        return cls(view, poses, surface)

    @classmethod
    def of_frame(cls, gbuffer, scene: Scene, settings: FrameSettings, seed: int, frame: int, t: float) -> Geometry:
        """:meth:`of` the gbuffer of frame ``frame`` of the run of ``seed`` at instant ``t``, through the view it was
        splatted with (its jitter, :meth:`View.of`): the geometry a sequence hands TAA."""
        return cls.of(gbuffer, View.of(scene, settings, seed, frame), scene, t)

    @property
    def size(self) -> tuple[int, int]:
        return self.view.frame.width, self.view.frame.height

    def at(self, pixel):
        """(instance, normal, world point, covered) of pixels ``pixel``, from their surface keys."""
        depth, instance, normal = unpack_surface(dr.gather(UInt64, self.surface, pixel))
        covered = ~dr.isinf(depth)
        point = self.view.vec("position") + dr.select(covered, depth, 0.0) * self.view.pixel_ray(pixel)
        return instance, normal, point, covered


def _covered(gbuffer) -> dict:
    """The depth, instance and normal of a read-back gbuffer's covered pixels, uploaded as the resolve holds them."""
    pixel = np.flatnonzero(gbuffer.coverage.reshape(-1))
    return {
        "pixel": device_array(pixel, UInt32),
        "depth": device_array(gbuffer.depth.reshape(-1)[pixel]),
        "instance": device_array(gbuffer.instance.reshape(-1)[pixel], UInt32),
        "normal": Array3f(*(device_array(gbuffer.normal.reshape(-1, 3)[pixel, c]) for c in range(3))),
    }


def _affine(pose) -> np.ndarray:
    """A pose as the (3, 4) matrix ``[s R | T]``."""
    return np.concatenate([pose.scale * pose.rotation, pose.translation[:, None]], axis=1)


@dataclass(frozen=True)
class RelativeMotion:
    """Each instance's motion from t back to t − dt as one affine map per instance, ``p' = A p + b`` with
    ``A = s' R' Rᵀ / s`` and ``b = T' − A T``, and the turn of its normals ``R' Rᵀ``; on the device, 12 and 9 Floats
    per instance, row-major. None of them where no instance moved (:func:`relative_motion`)."""

    affine: object
    turn: object

    def to_before(self, p, i):
        """World points ``p`` of instances ``i`` at t, where they were at t − dt."""
        rows = [Array3f(*(dr.gather(Float, self.affine, 12 * i + 4 * r + c) for c in range(3))) for r in range(3)]
        return apply(rows, p) + Array3f(*(dr.gather(Float, self.affine, 12 * i + 4 * r + 3) for r in range(3)))

    def turned(self, n, i):
        """Normals ``n`` of instances ``i`` at t, turned as they were at t − dt."""
        return apply(matrix_rows(self.turn, i), n)


def relative_motion(now: Geometry, before: Geometry) -> RelativeMotion | None:
    """The instances' motion between two frames (:class:`RelativeMotion`), None when every pose is the same."""
    if np.array_equal(now.poses, before.poses):
        return None
    a = before.poses[:, :, :3] @ np.linalg.inv(now.poses[:, :, :3])
    b = before.poses[:, :, 3] - np.einsum("nij,nj->ni", a, now.poses[:, :, 3])
    scale = np.cbrt(np.linalg.det(a))[:, None, None]  # s' / s: A is that times a rotation
    affine = np.concatenate([a, b[:, :, None]], axis=2)
    return RelativeMotion(device_array(affine.ravel()), device_array((a / scale).ravel()))


EMPTY_SURFACE = 0x7F800000 << 32  # the surface key of an empty pixel: depth ∞


def surface_key(depth, instance, normal):
    """What the geometric test reads of a texel, in one UInt64: ``depth bits << 32 | (instance mod 2¹⁶) << 16 |
    octahedral normal`` (8 bits per coordinate); an empty texel has depth ∞. Instance ids are below
    :data:`shared_scene.scene.MAX_INSTANCES` = 2¹⁶."""
    e = octahedral_encode(normal) * 127.5 + 127.5
    low = (instance & 0xFFFF) << 16 | UInt32(dr.clip(e.x, 0.0, 255.0)) << 8 | UInt32(dr.clip(e.y, 0.0, 255.0))
    return UInt64(dr.reinterpret_array(UInt32, depth)) << 32 | UInt64(low)


def unpack_surface(key):
    """(depth, instance mod 2¹⁶, normal) of :func:`surface_key`s."""
    low = UInt32(key & UInt64(0xFFFFFFFF))
    e = Array2f(Float((low >> 8) & 0xFF), Float(low & 0xFF)) * (1.0 / 127.5) - 1.0
    return dr.reinterpret_array(Float, UInt32(key >> 32)), low >> 16, octahedral_decode(e)


def motion_vectors(p, instance, covered, now: Geometry, before: Geometry, direction=None, moved=None):
    """(mx, my, z', p'): each point's motion in pixels from t − dt to t, its view depth at t − dt and where it was
    then (module docstring, Motion). ``p`` are world points at t of instances ``instance`` where ``covered``;
    elsewhere ``direction`` (the pixels' ray directions) is followed to infinity. ``moved`` is
    :func:`relative_motion` of the two frames, found when not given."""
    moved = relative_motion(now, before) if moved is None else moved
    p_before = p if moved is None else moved.to_before(p, dr.select(covered, instance, 0))
    x1, y1, _ = now.view.project(p)
    x0, y0, z0 = before.view.project(p_before)
    if direction is not None:
        dx1, dy1, _ = now.view.project(direction, direction=True)
        dx0, dy0, _ = before.view.project(direction, direction=True)
        x1, y1 = dr.select(covered, x1, dx1), dr.select(covered, y1, dy1)
        x0, y0, z0 = dr.select(covered, x0, dx0), dr.select(covered, y0, dy0), dr.select(covered, z0, dr.inf)
    return x1 - x0, y1 - y0, z0, p_before


def _weights_catmull_rom(t):
    """Catmull-Rom weights of the taps at −1, 0, 1, 2 for a sample at fraction t past tap 0."""
    return (
        t * (-0.5 + t * (1.0 - 0.5 * t)),
        1.0 + t * t * (-2.5 + 1.5 * t),
        t * (0.5 + t * (2.0 - 1.5 * t)),
        t * t * (-0.5 + 0.5 * t),
    )


def _taps(u, size: int, kind: str):
    """(texel indices, weights) along one axis of a sample at continuous coordinate u (texel k's centre at
    k + ½), clamped to the image."""
    f = u - 0.5
    base = dr.floor(f)
    t = f - base
    if kind == "bilinear":
        offsets, weights = (0, 1), (1.0 - t, t)
    else:
        offsets, weights = (-1, 0, 1, 2), _weights_catmull_rom(t)
    index = [UInt32(dr.clip(Int32(base) + k, 0, size - 1)) for k in offsets]
    return index, weights


def sample_history(image, x, y, size: tuple[int, int], kind: str):
    """``image`` (RGBA over W·H texels, :func:`pack`) filtered at continuous pixel positions (x, y): bilinear, or
    Catmull-Rom over the 4×4 texels around (x, y) less its four corners, whose weights (products of the two
    negative lobes, at most 0.0055 each) are dropped and the rest renormalised, as Jimenez's 5-tap filter does."""
    w, h = size
    ix, wx = _taps(x, w, kind)
    iy, wy = _taps(y, h, kind)
    corners = {(0, 0), (0, 3), (3, 0), (3, 3)} if kind == "catmull_rom" else set()
    out, total = dr.zeros(Array3f, dr.width(x)), dr.zeros(Float, dr.width(x))
    for b, (row, weight_y) in enumerate(zip(iy, wy, strict=True)):
        for a, (column, weight_x) in enumerate(zip(ix, wx, strict=True)):
            if (a, b) in corners:
                continue
            weight = weight_x * weight_y
            out += weight * fetch(image, row * w + column)
            total += weight
    return out / total


def neighbourhood(image, size: tuple[int, int]):
    """(min, max, mean, standard deviation) of each pixel's 3×3 neighbourhood of an RGBA image (:func:`pack`) in
    YCoCg (clamped at the edges)."""
    w, h = size
    pixel = dr.arange(UInt32, w * h)
    px, py = Int32(pixel % w), Int32(pixel // w)
    lo, hi = Array3f(dr.inf), Array3f(-dr.inf)
    s1, s2 = dr.zeros(Array3f, w * h), dr.zeros(Array3f, w * h)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            q = UInt32(dr.clip(py + dy, 0, h - 1)) * w + UInt32(dr.clip(px + dx, 0, w - 1))
            c = to_ycocg(fetch(image, q))
            lo, hi = dr.minimum(lo, c), dr.maximum(hi, c)
            s1, s2 = s1 + c, s2 + c * c
    mean = s1 / 9.0
    return lo, hi, mean, dr.sqrt(dr.maximum(s2 / 9.0 - mean * mean, 0.0))


def clip_towards(h, centre, extent):
    """``h`` moved along the line to the box's centre until it lies in the box ``centre ± extent`` (Playdead)."""
    v = h - centre
    ratio = dr.abs(v) / dr.maximum(extent, 1e-6)
    a = dr.maximum(dr.maximum(ratio.x, ratio.y), ratio.z)
    return dr.select(a > 1.0, centre + v / a, h)


@dataclass(frozen=True)
class History:
    """One layer's history over the frame's pixels, as RGBA images (:func:`pack`): the resolved colour and, in the
    geometric mode, the second moments of its YCoCg with the frames it holds as the fourth channel (None
    otherwise)."""

    colour: object
    moments: object = None


class FrameState:
    """What a sequence carries from frame to frame for TAA: the previous frame's :class:`Geometry` and each
    layer's :class:`History` (none before the first frame)."""

    def __init__(self):
        self.geometry: Geometry | None = None
        self.histories: dict[str, History] = {}


@dataclass(frozen=True)
class Reprojection:
    """Per pixel of the frame: where its history is (x, y in the previous frame's pixels), whether it has one (on
    screen, and the same surface where the mode tests geometry), and its motion vector (mx, my)."""

    x: object
    y: object
    valid: object
    mx: object
    my: object
    exact: object = None  # geometric: the nearest texel itself shows the surface (else only a neighbour does)


def reproject(now: Geometry, before: Geometry, settings: FrameSettings) -> Reprojection:
    """Every pixel's history position and validity (module docstring, Motion and Validation). The 3×3 search runs
    only over the pixels whose nearest texel fails, compressed (a few per cent of them)."""
    w, h = now.size
    moved = relative_motion(now, before)
    pixel = dr.arange(UInt32, w * h)
    x, y, mx, my, test = _reprojected(now, before, moved, pixel, settings)
    valid = (x >= 0.0) & (y >= 0.0) & (x < w) & (y < h)
    if settings.taa != "geometric" and not settings.taa_depth_reject:
        dr.eval(x, y, valid, mx, my)  # apart from the resolve: fused, the two kernels take longer than both
        return Reprojection(x, y, valid, mx, my)
    exact = test.passes(x, y, 0, 0)
    searched = valid & ~exact
    dr.eval(x, y, valid, mx, my, exact, searched)
    found = Bool(exact)
    rest = dr.compress(searched)
    if dr.width(rest):
        xr, yr, _, _, near_test = _reprojected(now, before, moved, rest, settings)
        near = dr.zeros(Bool, dr.width(rest))
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dx or dy:
                    near |= near_test.passes(xr, yr, dx, dy)
        depth_before, _, _ = unpack_surface(dr.gather(UInt64, before.surface, _nearest(xr, yr, (w, h))))
        near |= splat_hole(now, rest) & ~dr.isinf(depth_before)
        dr.scatter(found, near, rest)
    return Reprojection(x, y, valid & found, mx, my, exact)


def _reprojected(now: Geometry, before: Geometry, moved, pixel, settings: FrameSettings):
    """For pixels ``pixel``: where their history is (x, y), their motion vectors (mx, my) and their
    :class:`SurfaceTest`, all from their surface keys."""
    w = now.size[0]
    cx, cy = Float(pixel % w) + 0.5, Float(pixel // w) + 0.5
    instance, normal, point, covered = now.at(pixel)
    mx, my, z_expected, p_before = motion_vectors(
        point, instance, covered, now, before, _centre_rays(now.view, cx, cy), moved
    )
    test = SurfaceTest.of(before, instance, normal, covered, z_expected, p_before, moved, settings)
    return cx - mx, cy - my, mx, my, test


def splat_hole(now: Geometry, pixel, least: int = HOLE_NEIGHBOURS):
    """Whether each pixel of ``pixel`` is empty with at least ``least`` of its 8 neighbours covered: a hole the
    stochastic splat left in a surface, not a view of the sky."""
    w, h = now.size
    px, py = Int32(pixel % w), Int32(pixel // w)
    covered = dr.zeros(UInt32, dr.width(pixel))
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if dx or dy:
                q = UInt32(dr.clip(py + dy, 0, h - 1)) * w + UInt32(dr.clip(px + dx, 0, w - 1))
                covered += dr.select(_is_empty(dr.gather(UInt64, now.surface, q)), 0, 1)
    return _is_empty(dr.gather(UInt64, now.surface, pixel)) & (covered >= least)


def _is_empty(key):
    """Whether surface keys are an empty pixel's (depth ∞)."""
    return UInt32(key >> 32) == 0x7F800000


def _centre_rays(view: View, cx, cy):
    """Directions through continuous pixel positions (cx, cy) of ``view``, without jitter."""
    w, h = view.frame.width, view.frame.height
    sx = (cx * (2.0 / w) - 1.0) * view.tx
    sy = (1.0 - cy * (2.0 / h)) * view.ty
    return view.vec("forward") + sx * view.vec("right") + sy * view.vec("up")


def _nearest(x, y, size: tuple[int, int]):
    """The index of the texel that holds continuous position (x, y), clamped to the image."""
    w, h = size
    return UInt32(dr.clip(Int32(y), 0, h - 1)) * w + UInt32(dr.clip(Int32(x), 0, w - 1))


@dataclass(frozen=True)
class SurfaceTest:
    """What some pixels expect of the texel that showed their surface in the previous frame (module docstring,
    Validation): their instance, their depth there within the tolerance, and their normal turned back to t − dt."""

    before: Geometry
    instance: object
    covered: object
    depth: object
    tolerance: object
    normal: object
    settings: FrameSettings

    @classmethod
    def of(cls, before: Geometry, instance, normal, covered, z_expected, p_before, moved, settings) -> SurfaceTest:
        """The test of pixels showing ``instance`` with ``normal`` where ``covered``, expected at depth
        ``z_expected`` in the previous camera, at ``p_before``."""
        turned = normal if moved is None else moved.turned(normal, dr.select(covered, instance, 0))
        seen_from = dr.normalize(before.view.vec("position") - p_before)
        slope = dr.maximum(dr.abs(dr.dot(turned, seen_from)), 0.1)
        tolerance = settings.taa_depth_tolerance * z_expected / (before.view.f_px * slope)
        return cls(before, instance, covered, z_expected, tolerance, turned, settings)

    def passes(self, x, y, dx: int, dy: int):
        """Whether the texel (dx, dy) from the one nearest (x, y) in the previous frame shows each pixel's surface,
        or is empty where the pixel is."""
        w, h = self.before.size
        texel = UInt32(dr.clip(Int32(y) + dy, 0, h - 1)) * w + UInt32(dr.clip(Int32(x) + dx, 0, w - 1))
        depth, instance, normal = unpack_surface(dr.gather(UInt64, self.before.surface, texel))
        same = dr.abs(depth - self.depth) <= self.tolerance
        same &= dr.dot(self.normal, normal) >= self.settings.taa_normal_tolerance
        if self.settings.taa_instance_test:
            same &= instance == self.instance
        return dr.select(self.covered, same, dr.isinf(depth))


CONTINUOUS = ("taa_alpha", "taa_gamma", "taa_temporal_gamma")  # the knobs :func:`temporal_resolve` may take as arrays


def _knob(settings: FrameSettings, knobs: dict | None, name: str):
    """A continuous knob: from ``knobs`` (Dr.Jit scalars, e.g. with gradients enabled) where given, else the
    settings' value."""
    return knobs[name] if knobs and name in knobs else getattr(settings, name)


def _blend_weight(yc, yh, valid, held, settings: FrameSettings, knobs: dict | None = None):
    """α per pixel (module docstring, Blend), 1 where the history is not valid; and the new history length from
    the frames the history ``held`` (geometric mode)."""
    length = None
    if settings.taa == "geometric":
        length = dr.select(valid, held + 1.0, 1.0)
        alpha = dr.maximum(1.0 / length, _knob(settings, knobs, "taa_alpha"))
    elif settings.taa_anti_flicker:
        difference = dr.abs(yc.x - yh.x) / dr.maximum(dr.maximum(yc.x, yh.x), FLICKER_LUMA_FLOOR)
        feedback = dr.lerp(settings.taa_feedback_min, settings.taa_feedback_max, dr.square(1.0 - difference))
        alpha = 1.0 - feedback
    else:
        alpha = Float(_knob(settings, knobs, "taa_alpha"))
    return dr.select(valid, alpha, 1.0), length


def resolve_layer(current, history, reprojection, now: Geometry, settings: FrameSettings, knobs: dict | None = None):
    """One layer's new :class:`History` (its ``colour`` the TAA output) from ``current``, an RGBA image over the
    frame's pixels (:func:`pack`; module docstring, Validation and Blend). ``knobs`` may give the
    :data:`CONTINUOUS` knobs as Dr.Jit scalars (with gradients enabled, for :mod:`tuning.gradient`)."""
    size, geometric = now.size, settings.taa == "geometric"
    pixel = dr.arange(UInt32, size[0] * size[1])
    yc = to_ycocg(fetch(current, pixel))
    if history is None or reprojection is None:
        return History(current, pack(yc * yc, 1.0) if geometric else None)
    lo, hi, mean, sigma = neighbourhood(current, size)
    r = reprojection
    yh = to_ycocg(sample_history(history.colour, r.x, r.y, size, settings.taa_history_filter))
    moment2 = held = None
    if settings.taa == "clamp":
        yh = dr.clip(yh, lo, hi)
    elif settings.taa == "variance":
        yh = clip_towards(yh, mean, _knob(settings, knobs, "taa_gamma") * sigma)
    else:
        moments = dr.gather(Array4f, history.moments, _nearest(r.x, r.y, size))
        moment2, held = Array3f(moments.x, moments.y, moments.z), moments.w
        sigma_t = dr.select(r.exact, dr.sqrt(dr.maximum(moment2 - yh * yh, 0.0)), 0.0)
        gamma, gamma_t = (_knob(settings, knobs, name) for name in ("taa_gamma", "taa_temporal_gamma"))
        yh = clip_towards(yh, mean, gamma * sigma + gamma_t * sigma_t)
    alpha, length = _blend_weight(yc, yh, r.valid, held, settings, knobs)
    if settings.taa_luma_weight:
        wc, wh = alpha / (1.0 + dr.maximum(yc.x, 0.0)), (1.0 - alpha) / (1.0 + dr.maximum(yh.x, 0.0))
        out = (wc * yc + wh * yh) / (wc + wh)
    else:
        out = dr.lerp(yh, yc, alpha)
    moments = pack(dr.lerp(moment2, yc * yc, alpha), length) if geometric else None
    return History(pack(dr.maximum(from_ycocg(out), 0.0)), moments)


def temporal_resolve(state: FrameState, geometry: Geometry, layers: dict, settings: FrameSettings, knobs=None):
    """Each layer (name → RGBA image over the frame's pixels, :func:`pack`) resolved against its history, which it
    replaces, and the frame's :class:`Reprojection` (None on the first frame); ``knobs`` as :func:`resolve_layer`
    takes them. With ``taa`` "off" the layers pass unchanged."""
    before = state.geometry
    reprojection = reproject(geometry, before, settings) if before is not None else None
    out = {}
    for name, image in layers.items():
        if settings.taa == "off":
            out[name] = image
            continue
        history = resolve_layer(image, state.histories.get(name), reprojection, geometry, settings, knobs)
        state.histories[name] = history
        out[name] = history.colour
    state.geometry = geometry
    fresh = [a for h in state.histories.values() for a in (h.colour, h.moments) if a is not None]
    dr.eval(*fresh, *(() if reprojection is None else (reprojection.mx, reprojection.my, reprojection.valid)))
    return out, reprojection


def accumulated(ctx: FrameContext) -> dict:
    """The layers TAA keeps histories of, as RGBA images (:func:`pack`): the radiance, or with ``taa_layers`` each
    stage's share of it (by stage name) and every plane layer (``AO``), each a Float put in all three channels."""
    if not ctx.layers:
        return {}
    if not ctx.settings.taa_layers:
        return {RADIANCE: pack(ctx.layers[RADIANCE])}
    planes = {name: image for name, image in ctx.layers.items() if not isinstance(image, Array3f)}
    return {
        **{name: pack(share) for name, share in ctx.shares.items()},
        **{name: pack(Array3f(image, image, image)) for name, image in planes.items()},
    }


class TemporalStage(Stage):
    """TAA over a sequence's run (:func:`temporal_resolve` of :func:`accumulated`, with or without lighting):
    products (resolved RGBA layers, :class:`Reprojection` or None on the first frame)."""

    name = timer = "taa"

    def enabled(self, ctx: FrameContext) -> bool:
        return ctx.state is not None

    def run(self, ctx: FrameContext) -> Output:
        geometry = Geometry.of_frame(ctx.gbuffer, ctx.scene, ctx.settings, ctx.seed, ctx.frame, ctx.time)
        return Output(products=temporal_resolve(ctx.state, geometry, accumulated(ctx), ctx.settings))

"""Temporal antialiasing: each frame's stochastic layers accumulated into a history that follows exact motion.

Motion. A covered pixel shows the world point p of instance i (the gbuffer's position: its ray's hit on the
point's tangent plane). Its model point is ``x = Rᵀ (p − T) / s`` (the instance's pose at t,
:mod:`shared_scene.motion`); at t − dt it was ``p' = T' + s' R' x``, and the pixel's motion vector is
``m = π_t(p) − π_{t−dt}(p')``, π a camera's projection to continuous pixel coordinates (:meth:`View.project`). An
empty pixel sees the sky at infinity: its motion is the camera's turn alone, π of its ray's direction. The vectors
are exact for rigid motion; an animated edit's surface moves with its instance only.

History. Pixel centre c reads the history at ``c − m`` with Catmull-Rom weights over the 4×4 texels around it,
less the corners (``taa_history_filter``; or bilinear over 2×2), its moments bilinearly; a position off the screen
has no history.

Validation (``taa``):

- ``clamp``, the seed's colour box: the history is clamped to the min/max box of the current 3×3 neighbourhood in
  YCoCg;
- ``variance``: the history is clipped towards the centre of the box ``μ ± γσ`` of the neighbourhood's YCoCg
  moments (Salvi), γ = ``taa_gamma``;
- ``geometric``: validity comes from geometry. One of the 3×3 texels around ``c − m`` must show the same instance
  (``taa_instance_test``), at the depth that p' has in the previous camera within ``taa_depth_tolerance`` pixel
  footprints there divided by ``max(|n·v|, 0.1)``, with a normal agreeing with the current one turned from t to
  t − dt (cosine ≥ ``taa_normal_tolerance``); an empty pixel needs an empty texel. (One texel suffices: a
  pixel on a silhouette blends both sides, and so does its history.) Invalid history is
  dropped. Where the nearest texel itself passes, the history is clipped to ``μ ± (γ σ + γ_t σ_t)``, σ_t the
  pixel's temporal deviation from its accumulated moments (``E[y²] − E[y]²`` per YCoCg channel, γ_t =
  ``taa_temporal_gamma``): a noisy pixel's history is averaged with its noise rather than clipped to its
  neighbours' noise, and a change larger than that noise (a moving shadow) is still clipped. Where only a
  neighbour passes (a silhouette, or a surface just uncovered beside one), the filtered history may hold the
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

from shared_scene.backend import array_module

from ..gbuffer import NO_ID
from ..points import octahedral_decode, octahedral_encode
from ..settings import FrameSettings
from ..splat.scene import InstancePoses, apply, matrix_rows
from ..splat.view import View

_m = array_module()
Float, UInt32, UInt64, Int32, Bool = _m.Float, _m.UInt32, _m.UInt64, _m.Int32, _m.Bool
Array2f, Array3f = _m.Array2f, _m.Array3f

FLICKER_LUMA_FLOOR = 0.2  # Playdead's floor of the luma in the anti-flicker difference


def to_ycocg(c):
    """``(y, co, cg) = (r/4 + g/2 + b/4, r/2 − b/2, −r/4 + g/2 − b/4)``."""
    return Array3f(0.25 * c.x + 0.5 * c.y + 0.25 * c.z, 0.5 * c.x - 0.5 * c.z, -0.25 * c.x + 0.5 * c.y - 0.25 * c.z)


def from_ycocg(c):
    """The inverse of :func:`to_ycocg`: ``(y + co − cg, y + cg, y − co − cg)``."""
    return Array3f(c.x + c.y - c.z, c.x + c.z, c.x - c.y - c.z)


@dataclass(frozen=True)
class Geometry:
    """One frame's geometry over all H·W pixels, as TAA sees it: the view and instance poses it was drawn with,
    world position and normal, instance id (NO_ID where empty), and each pixel's :func:`surface_key`."""

    view: View
    poses: InstancePoses
    position: object
    normal: object
    instance: object
    surface: object

    @classmethod
    def of(cls, gbuffer, view: View, poses: InstancePoses) -> Geometry:
        """The full-frame geometry of a gbuffer fresh from the resolve (its device arrays)."""
        h, w = gbuffer.shape
        device = gbuffer.device or {}
        depth, position = dr.full(Float, dr.inf, h * w), dr.zeros(Array3f, h * w)
        normal, instance = dr.zeros(Array3f, h * w), dr.full(UInt32, NO_ID, h * w)
        if device and dr.width(device["pixel"]):
            pixel = device["pixel"]
            for image, key in ((depth, "depth"), (position, "position"), (normal, "normal"), (instance, "instance")):
                dr.scatter(image, device[key], pixel)
        surface = surface_key(depth, instance, normal)
        dr.eval(position, normal, instance, surface)
        return cls(view, poses, position, normal, instance, surface)

    @property
    def size(self) -> tuple[int, int]:
        return self.view.frame.width, self.view.frame.height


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


def model_points(p, i, poses: InstancePoses):
    """The model-space points of world points ``p`` of instances ``i``: ``Rᵀ (p − T) / s``."""
    rel = (p - dr.gather(Array3f, poses.translation, i)) / dr.gather(Float, poses.scale, i)
    return transpose_apply(matrix_rows(poses.rotation, i), rel)


def transpose_apply(rows, v):
    """``Rᵀ v`` for R given by its rows."""
    return v.x * rows[0] + v.y * rows[1] + v.z * rows[2]


def motion_vectors(p, instance, covered, now: Geometry, before: Geometry, direction=None):
    """(mx, my, z'): each point's motion in pixels from t − dt to t and its view depth at t − dt (module docstring,
    Motion). ``p`` are world points at t of instances ``instance`` where ``covered``; elsewhere ``direction`` (the
    pixels' ray directions) is followed to infinity."""
    i = dr.select(covered, instance, 0)
    p_before = before.poses.to_world(i, model_points(p, i, now.poses))
    x1, y1, _ = now.view.project(p)
    x0, y0, z0 = before.view.project(p_before)
    if direction is not None:
        dx1, dy1, _ = now.view.project(direction, direction=True)
        dx0, dy0, _ = before.view.project(direction, direction=True)
        x1, y1 = dr.select(covered, x1, dx1), dr.select(covered, y1, dy1)
        x0, y0, z0 = dr.select(covered, x0, dx0), dr.select(covered, y0, dy0), dr.select(covered, z0, dr.inf)
    return x1 - x0, y1 - y0, z0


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
    """``image`` (an Array3f over W·H texels) filtered at continuous pixel positions (x, y): bilinear, or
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
            out += weight * dr.gather(Array3f, image, row * w + column)
            total += weight
    return out / total


def neighbourhood(image, size: tuple[int, int], instance=None):
    """(min, max, mean, standard deviation) of each pixel's 3×3 neighbourhood in YCoCg (clamped at the edges), and
    with ``instance`` ids the mean over the neighbours that show the pixel's own instance."""
    w, h = size
    pixel = dr.arange(UInt32, w * h)
    px, py = Int32(pixel % w), Int32(pixel // w)
    lo, hi = Array3f(dr.inf), Array3f(-dr.inf)
    s1, s2, own, count = dr.zeros(Array3f, w * h), dr.zeros(Array3f, w * h), dr.zeros(Array3f, w * h), Float(0.0)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            q = UInt32(dr.clip(py + dy, 0, h - 1)) * w + UInt32(dr.clip(px + dx, 0, w - 1))
            c = to_ycocg(dr.gather(Array3f, image, q))
            lo, hi = dr.minimum(lo, c), dr.maximum(hi, c)
            s1, s2 = s1 + c, s2 + c * c
            if instance is not None:
                same = dr.gather(UInt32, instance, q) == instance
                own, count = own + dr.select(same, c, 0.0), count + dr.select(same, 1.0, 0.0)
    mean = s1 / 9.0
    return lo, hi, mean, dr.sqrt(dr.maximum(s2 / 9.0 - mean * mean, 0.0)), own / dr.maximum(count, 1.0)


def clip_towards(h, centre, extent):
    """``h`` moved along the line to the box's centre until it lies in the box ``centre ± extent`` (Playdead)."""
    v = h - centre
    ratio = dr.abs(v) / dr.maximum(extent, 1e-6)
    a = dr.maximum(dr.maximum(ratio.x, ratio.y), ratio.z)
    return dr.select(a > 1.0, centre + v / a, h)


@dataclass(frozen=True)
class History:
    """One layer's history over the frame's pixels: the resolved colour (RGB) and, in the geometric mode, the
    second moments of its YCoCg and the frames it holds (None otherwise)."""

    colour: object
    moment2: object = None
    length: object = None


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
    """Every pixel's history position and validity (module docstring, Motion and Validation)."""
    w, h = now.size
    pixel = dr.arange(UInt32, w * h)
    cx, cy = Float(pixel % w) + 0.5, Float(pixel // w) + 0.5
    covered = now.instance != NO_ID
    mx, my, z_expected = motion_vectors(
        now.position, now.instance, covered, now, before, _centre_rays(now.view, cx, cy)
    )
    x, y = cx - mx, cy - my
    valid = (x >= 0.0) & (y >= 0.0) & (x < w) & (y < h)
    exact = None
    if settings.taa == "geometric" or settings.taa_depth_reject:
        exact, found = _same_surface(now, before, covered, x, y, z_expected, settings)
        valid &= found
    return Reprojection(x, y, valid, mx, my, exact)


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


def _same_surface(now: Geometry, before: Geometry, covered, x, y, z_expected, settings: FrameSettings):
    """Whether the texel nearest (x, y) in the previous frame shows the pixel's surface (module docstring,
    Validation: instance, depth, normal), or, for an empty pixel, is empty; and whether one of the 3×3 texels
    around it does."""
    w, h = before.size
    i = dr.select(covered, now.instance, 0)
    turned = apply(
        matrix_rows(before.poses.rotation, i), transpose_apply(matrix_rows(now.poses.rotation, i), now.normal)
    )
    seen_from = before.view.vec("position") - before.poses.to_world(i, model_points(now.position, i, now.poses))
    slope = dr.maximum(dr.abs(dr.dot(turned, dr.normalize(seen_from))), 0.1)
    tolerance = settings.taa_depth_tolerance * z_expected / (before.view.f_px * slope)
    x0, y0 = Int32(x), Int32(y)
    nearest, found = None, dr.zeros(Bool, dr.width(x))
    for dy in (0, -1, 1):
        for dx in (0, -1, 1):
            texel = UInt32(dr.clip(y0 + dy, 0, h - 1)) * w + UInt32(dr.clip(x0 + dx, 0, w - 1))
            depth, instance, normal = unpack_surface(dr.gather(UInt64, before.surface, texel))
            same = dr.abs(depth - z_expected) <= tolerance
            same &= dr.dot(turned, normal) >= settings.taa_normal_tolerance
            if settings.taa_instance_test:
                same &= instance == (now.instance & 0xFFFF)
            same = dr.select(covered, same, dr.isinf(depth))
            nearest = same if nearest is None else nearest
            found |= same
    return nearest, found


def _blend_weight(yc, yh, valid, history: History, reprojection: Reprojection, size, settings: FrameSettings):
    """α per pixel (module docstring, Blend), 1 where the history is not valid; and the new history length."""
    length = None
    if settings.taa == "geometric":
        held = dr.gather(Float, history.length, _nearest(reprojection.x, reprojection.y, size))
        length = dr.select(valid, held + 1.0, 1.0)
        alpha = dr.maximum(1.0 / length, settings.taa_alpha)
    elif settings.taa_anti_flicker:
        difference = dr.abs(yc.x - yh.x) / dr.maximum(dr.maximum(yc.x, yh.x), FLICKER_LUMA_FLOOR)
        feedback = dr.lerp(settings.taa_feedback_min, settings.taa_feedback_max, dr.square(1.0 - difference))
        alpha = 1.0 - feedback
    else:
        alpha = Float(settings.taa_alpha)
    return dr.select(valid, alpha, 1.0), length


def resolve_layer(current, history: History | None, reprojection: Reprojection | None, now: Geometry, settings):
    """One layer's new :class:`History` (its ``colour`` the TAA output) from ``current``, an Array3f over the
    frame's pixels (module docstring, Validation and Blend)."""
    size, geometric = now.size, settings.taa == "geometric"
    yc = to_ycocg(current)
    lo, hi, mean, sigma, own = neighbourhood(current, size, now.instance if geometric else None)
    if history is None or reprojection is None:
        if not geometric:
            return History(Array3f(current))
        return History(dr.maximum(from_ycocg(own), 0.0), own * own, dr.full(Float, 1.0, dr.width(current)))
    r, kind = reprojection, settings.taa_history_filter
    yh = to_ycocg(sample_history(history.colour, r.x, r.y, size, kind))
    moment2 = None
    if settings.taa == "clamp":
        yh = dr.clip(yh, lo, hi)
    elif settings.taa == "variance":
        yh = clip_towards(yh, mean, settings.taa_gamma * sigma)
    else:
        moment2 = sample_history(history.moment2, r.x, r.y, size, "bilinear")
        sigma_t = dr.select(r.exact, dr.sqrt(dr.maximum(moment2 - yh * yh, 0.0)), 0.0)
        yh = clip_towards(yh, mean, settings.taa_gamma * sigma + settings.taa_temporal_gamma * sigma_t)
        yc = dr.select(r.valid, yc, own)  # a pixel without history starts from its own surface's neighbours
    alpha, length = _blend_weight(yc, yh, r.valid, history, r, size, settings)
    if settings.taa_luma_weight:
        wc, wh = alpha / (1.0 + dr.maximum(yc.x, 0.0)), (1.0 - alpha) / (1.0 + dr.maximum(yh.x, 0.0))
        out = (wc * yc + wh * yh) / (wc + wh)
    else:
        out = dr.lerp(yh, yc, alpha)
    if geometric:
        moment2 = dr.lerp(moment2, yc * yc, alpha)
    return History(dr.maximum(from_ycocg(out), 0.0), moment2, length)


def temporal_resolve(state: FrameState, geometry: Geometry, layers: dict, settings: FrameSettings):
    """Each layer (name → Array3f over the frame's pixels) resolved against its history, which it replaces, and
    the frame's :class:`Reprojection` (None on the first frame). With ``taa`` "off" the layers pass unchanged."""
    before = state.geometry
    reprojection = reproject(geometry, before, settings) if before is not None else None
    out = {}
    for name, image in layers.items():
        if settings.taa == "off":
            out[name] = image
            continue
        history = resolve_layer(image, state.histories.get(name), reprojection, geometry, settings)
        state.histories[name] = history
        out[name] = history.colour
    state.geometry = geometry
    fresh = [a for h in state.histories.values() for a in (h.colour, h.moment2, h.length) if a is not None]
    dr.eval(*fresh, *(() if reprojection is None else (reprojection.mx, reprojection.my, reprojection.valid)))
    return out, reprojection

"""1-bit voxel cascades of the scene's surface for long-range occlusion: C nested cubes of S³ voxels around the
camera, built every frame by atomic OR from the LOD-adapted points, and marched by the AO rays (:mod:`.ao`).

Cascades. Cascade c (0 the finest) is a cube of half-side ``H_c = H / 2^(C − 1 − c)`` and voxel ``v_c = 2 H_c / S``
in front of the camera: its centre is ``e + H_c f`` (e the camera, f its forward axis; the camera sits on the back
face, so a cube covers view depths 0 to 2 H_c, not the space behind the camera), snapped to the cascade's own voxel
grid (a static scene's voxels stay put while the camera moves within a voxel). The outermost cube is centred on
the camera instead, with H the Chebyshev distance from the camera to the scene box's farthest corner plus the AO
distance, so every AO ray of every visible surface stays inside it.

Build. For each cascade and each instance whose box meets it, the coarsest LOD cloud whose point spacing
``ℓ = v_l s`` (s the instance's scale) is at most ``v_c / 2`` (level 0 when none is that fine): every one of its
points, in world space, sets the bit of its voxel, ``scatter_reduce(Or)`` into 32-bit words. Where even level 0 is
coarser than the voxel (ℓ > v_c), a point sets the k³ voxels about it, ``k = ⌈ℓ / v_c⌉``, so its share of the
surface leaves no holes between its neighbours' voxels. Only the surface is marked, a shell about one voxel
(k voxels) thick.

March (:meth:`VoxelCascades.blocked`). A ray from a surface point x with normal n is sampled at
``q = x + o_c n + t ω`` for t from ``t_start`` in steps of ``v_c / 2``, c the finest cascade that holds q; the offset
``o_c = √3 v_c`` lifts q off the voxels of x's own surface, which lie within √3 v_c of its tangent plane, so a plane
never occludes itself. The ray is blocked at the first set bit, and open when t reaches ``t_end`` or q leaves the
outermost cascade. The offset is a bias: occluders within about o_c of the surface are missed here (the z-buffer's
near range catches those on screen).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.camera import CameraFrame
from shared_scene.field import device_array, device_points, opaque_vector
from shared_scene.scene import Scene

from ..points import decode
from ..splat import SplatScene
from ..splat.scene import InstancePoses, apply
from .cascades import box_corners, instance_boxes, scene_box
from .stage import FrameContext, Output, Stage

_m = array_module()
Float, UInt32, Int32, Bool, Array3f = _m.Float, _m.UInt32, _m.Int32, _m.Bool, _m.Array3f

STEP = 0.5  # march step in voxels of the cascade that holds the sample
LIFT = math.sqrt(3.0)  # normal offset in voxels (module docstring)


@dataclass(frozen=True)
class VoxelCascades:
    """The cascades of one frame: ``bits`` (UInt32 words, cascade-major, x fastest), each cascade's low corner
    ``lo`` (C, 3) and voxel ``voxel`` (C,), S voxels a side."""

    bits: object
    lo: np.ndarray
    voxel: np.ndarray
    size: int
    points: int  # points splatted into them

    @property
    def count(self) -> int:
        return len(self.voxel)

    def occupancy(self) -> np.ndarray:
        """(C, S, S, S) bool, [c, z, y, x]: which voxels are set (for tests and figures)."""
        words = self.bits.numpy().view(np.uint32)
        bits = (words[:, None] >> np.arange(32, dtype=np.uint32)) & 1
        return bits.reshape(self.count, self.size, self.size, self.size).astype(bool)

    def finest_voxel(self, x):
        """The voxel size of the finest cascade holding each point x (the outermost's where none does)."""
        pitch = dr.full(Float, float(self.voxel[-1]), dr.width(x))
        for c in reversed(range(self.count - 1)):
            g = (x - opaque_vector(self.lo[c])) / dr.opaque(Float, float(self.voxel[c]))
            pitch = dr.select(_inside(g, self.size), dr.opaque(Float, float(self.voxel[c])), pitch)
        return pitch

    def march(self, x, n, d, t_start, t_end, hit=None, at=None, step: float = STEP, lift: float = LIFT):
        """(blocked, where) of each ray from x (normal n, direction d) over [t_start, t_end] (module docstring),
        sampled every ``step`` voxels, lifted ``lift`` voxels along n; ``n`` = 0 marches without the lift (a point
        in a medium); rays already ``hit`` (at ``at``) stay so, where they were, and are not marched. ``where`` is
        the sample in the first set voxel (undefined where open)."""

        def occupied(index, inside):
            word = dr.gather(UInt32, self.bits, index >> 5, inside)
            return ((word >> (index & 31)) & 1) != 0

        return march_cascades(self.lo, self.voxel, self.size, occupied, x, n, d, t_start, t_end, hit, at, step, lift)

    def blocked(self, x, n, d, t_start, t_end, hit=None, step: float = STEP, lift: float = LIFT):
        """Whether each ray meets a set voxel (:meth:`march`)."""
        return self.march(x, n, d, t_start, t_end, hit, step=step, lift=lift)[0]


def march_cascades(
    lo, voxel, size: int, occupied, x, n, d, t_start, t_end, hit=None, at=None, step=STEP, lift=LIFT, first: int = 0
):
    """The march of :meth:`VoxelCascades.march` over any nested cascades of ``size``³ cells (low corners ``lo``,
    cells ``voxel``, cascade-major, x fastest), from cascade ``first`` outwards (a sample only finer ones hold is
    taken in ``first``): ``occupied(index, inside)`` says which cells block a ray."""
    count = len(voxel)
    lo = [opaque_vector(v) for v in lo]
    voxel = [dr.opaque(Float, float(v)) for v in voxel]

    def body(t, hit, inside, at):
        chosen = dr.full(Int32, -1, dr.width(t))
        cell = dr.zeros(_m.Array3i, dr.width(t))
        pitch = dr.zeros(Float, dr.width(t))
        q = dr.zeros(Array3f, dr.width(t))
        for c in reversed(range(first, count)):
            sample = x + n * (lift * voxel[c]) + d * t
            g = (sample - lo[c]) / voxel[c]
            on = _inside(g, size)
            chosen = dr.select(on, c, chosen)
            cell = dr.select(on, _m.Array3i(dr.floor(g)), cell)
            pitch = dr.select(on, voxel[c], pitch)
            q = dr.select(on, sample, q)
        inside = chosen >= 0
        hit = inside & occupied(cell_index(UInt32(chosen), cell, size), inside)
        return t + step * pitch, hit, inside, dr.select(hit, q, at)

    width = dr.width(x)
    hit = dr.zeros(Bool, width) if hit is None else Bool(hit)
    at = dr.zeros(Array3f, width) if at is None else Array3f(at)
    start = (Float(t_start) + dr.zeros(Float, width), hit, dr.full(Bool, True, width), at)
    _, hit, _, at = dr.while_loop(start, lambda t, hit, inside, at: inside & ~hit & (t < t_end), body)
    return hit, at


def _inside(g, size: int):
    """Whether grid coordinates g (voxel units, from a cascade's low corner) lie in its [0, size)³."""
    return (g.x >= 0) & (g.y >= 0) & (g.z >= 0) & (g.x < size) & (g.y < size) & (g.z < size)


def cascade_extent(scene: Scene, t: float, reach: float) -> float:
    """H (module docstring): the Chebyshev distance from the camera to the scene box's farthest corner plus
    ``reach``."""
    lo, hi = scene_box(scene, t)
    eye = np.asarray(scene.camera.position, dtype=np.float64)
    return float(np.abs(box_corners(lo, hi) - eye).max()) + reach


def cascade_frame(scene: Scene, count: int, size: int, reach: float, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(lo (C, 3), voxel (C,)): each cascade's low corner and voxel (module docstring, Cascades)."""
    eye = CameraFrame.of(scene.camera)
    half = cascade_extent(scene, t, reach) / 2.0 ** np.arange(count - 1, -1, -1)
    voxel = 2.0 * half / size
    centre = eye.position + np.where(np.arange(count)[:, None] < count - 1, half[:, None], 0.0) * eye.forward
    lo = np.round(centre / voxel[:, None]) * voxel[:, None] - half[:, None]
    return lo, voxel


@dataclass(frozen=True)
class CascadePoints:
    """The points each cascade is built from (module docstring, Build), one lane per (cascade, point): its
    cascade, world position and normal, albedo and roughness, and the side k of the block of voxels it sets."""

    cascade: object  # UInt32
    position: object  # Array3f
    normal: object  # Array3f
    albedo: object  # Array3f
    roughness: object  # Float
    k: object  # Int32
    k_max: int

    @property
    def count(self) -> int:
        return dr.width(self.cascade)


def cascade_points(points: SplatScene, scene: Scene, lo: np.ndarray, voxel: np.ndarray, size: int, t: float):
    """The :class:`CascadePoints` of cascades (``lo``, ``voxel``) of ``size``³ voxels at time ``t``: for each
    cascade and each instance whose box meets it, its coarsest LOD cloud no coarser than half a voxel (module
    docstring, Build); None when there are none."""
    segments = []  # (cascade, instance, first point, count, k)
    boxes = instance_boxes(scene, t)
    for c in range(len(voxel)):
        for i, (inst, (box_lo, box_hi)) in enumerate(zip(scene.instances, boxes, strict=True)):
            if np.any(box_hi < lo[c]) or np.any(box_lo > lo[c] + size * voxel[c]):
                continue
            clouds = points.clouds[inst.model]
            fine = [level for level, (_, _, v) in enumerate(clouds) if v * inst.scale <= 0.5 * voxel[c]]
            first, n, spacing = clouds[max(fine) if fine else 0]
            if n:
                segments.append((c, i, first, n, int(np.ceil(spacing * inst.scale / voxel[c] - 1e-6))))
    if not segments:
        return None
    table = np.array(segments, dtype=np.int64)
    ends = np.cumsum(table[:, 3])
    ends_d = device_array(ends, UInt32)
    lane = dr.arange(UInt32, int(ends[-1]))
    seg = dr.zeros(UInt32, dr.width(lane))
    if len(segments) > 1:
        seg = dr.binary_search(0, len(segments) - 1, lambda k: dr.gather(UInt32, ends_d, k) <= lane)
    begin = dr.select(seg > 0, dr.gather(UInt32, ends_d, seg - 1, seg > 0), 0)
    inst = dr.gather(UInt32, device_array(table[:, 1], UInt32), seg)
    point = dr.gather(UInt32, device_array(table[:, 2], UInt32), seg) + lane - begin
    position, normal, albedo, roughness = decode(points, point, dr.gather(UInt32, points.point_cluster, point))
    poses = InstancePoses.at(scene, t)
    ks = np.maximum(table[:, 4], 1)
    return CascadePoints(
        cascade=dr.gather(UInt32, device_array(table[:, 0], UInt32), seg),
        position=poses.to_world(inst, position),
        normal=dr.normalize(apply(poses.rotation_rows(inst), normal)),
        albedo=albedo,
        roughness=roughness,
        k=Int32(dr.gather(UInt32, device_array(ks, UInt32), seg)),
        k_max=int(ks.max()),
    )


def voxel_cascades(
    points: SplatScene, scene: Scene, count: int, size: int, reach: float, t: float = 0.0
) -> VoxelCascades:
    """The ``count`` cascades of ``size``³ voxels of the scene at time ``t``, the outermost reaching ``reach``
    beyond the scene's farthest corner (module docstring)."""
    lo, voxel = cascade_frame(scene, count, size, reach, t)
    words = dr.zeros(UInt32, count * size**3 // 32)
    marked = cascade_points(points, scene, lo, voxel, size, t)
    if marked is not None:
        _mark(marked, words, lo, voxel, size)
    dr.eval(words)
    return VoxelCascades(words, lo, voxel, size, 0 if marked is None else marked.count)


def cell_index(cascade, cell, size: int):
    """The index of voxel ``cell`` (Array3i) of ``cascade`` (UInt32) in cascade-major, x-fastest order."""
    return ((cascade * size + UInt32(cell.z)) * size + UInt32(cell.y)) * size + UInt32(cell.x)


def block_cells(marked: CascadePoints, lo, voxel, size):
    """For each offset of the k³ block about every point (module docstring, Build): the cells' indices and which
    lanes set them (in the cascade, and within the point's own k)."""
    corner = dr.gather(Array3f, device_points(lo), marked.cascade)
    g = (marked.position - corner) / dr.gather(Float, device_array(voxel), marked.cascade)
    k = marked.k
    corner_cell = _m.Array3i(dr.floor(g + 0.5 - 0.5 * Float(k)))
    for dz, dy, dx in itertools.product(range(marked.k_max), repeat=3):
        cell = corner_cell + _m.Array3i(dx, dy, dz)
        yield cell_index(marked.cascade, cell, size), _inside(cell, size) & (dx < k) & (dy < k) & (dz < k)


def _mark(marked: CascadePoints, words, lo, voxel, size):
    """Set the bit of every point's voxel, or its k³ block (module docstring, Build)."""
    for index, ours in block_cells(marked, lo, voxel, size):
        dr.scatter_reduce(dr.ReduceOp.Or, words, UInt32(1) << (index & 31), index >> 5, ours)


class VoxelCascadeStage(Stage):
    """The 1-bit voxel cascades, built where the AO rays march them, the bounce is on (its radiance cascades share
    their grid) or the sky's light reaches the fog."""

    name = timer = "ao.voxels"

    def enabled(self, ctx: FrameContext) -> bool:
        if not (ctx.settings.lighting and ctx.sky is not None):
            return False
        s = ctx.settings
        return s.ao_trace != "zbuffer" or s.bounce or (ctx.sky.emits and ctx.medium is not None)

    def run(self, ctx: FrameContext) -> Output:
        s = ctx.settings
        cascades = voxel_cascades(ctx.points, ctx.scene, s.ao_cascades, s.ao_cascade_size, s.ao_distance, ctx.time)
        return Output(products=cascades)

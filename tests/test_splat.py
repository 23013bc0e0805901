"""The splatter against exact sphere tracing: coverage without holes, depth and normals, instances, DOF, seeds."""

from __future__ import annotations

import numpy as np
import pytest

from realtime.frames import Frames, frame_meta
from realtime.gbuffer import NO_ID
from realtime.io import read_frames, write_frames
from realtime.lod import build_lods
from realtime.settings import FrameSettings
from realtime.splat import SplatScene, splat
from realtime.splat.kernel import EMPTY, GAP_DEPTH_PIXELS, fill_gaps, keep_window
from realtime.splat.view import View
from shared_scene.camera import CameraFrame
from shared_scene.motion import axis_angle_matrix, instance_pose
from shared_scene.primitives import Cuboid, Ellipsoid, Torus
from shared_scene.scene import Camera, Instance, Model, Motion, Scene
from shared_scene.trace import sphere_trace

BLOB = Model(
    name="blob",
    edits=(
        Ellipsoid(radii=(0.5, 0.35, 0.4), albedo=(0.7, 0.4, 0.2), roughness=0.6),
        Cuboid(half_extents=(0.2,) * 3, translation=(0.3, 0.2, 0.1), blend=0.1),
        Cuboid(op="subtract", half_extents=(0.15,) * 3, translation=(-0.4, 0.2, 0.3)),
        Torus(major_radius=0.3, minor_radius=0.08, translation=(0, -0.3, 0)),
    ),
    resolution=128,
)


@pytest.fixture(scope="module")
def blob_points():
    return SplatScene.of({"blob": build_lods(BLOB)})


def view(direction, distance, resolution=(128, 96), **camera) -> Scene:
    d = np.asarray(direction, dtype=np.float64)
    position = tuple(d / np.linalg.norm(d) * distance)
    cam = Camera(position=position, target=(0.0, 0.0, 0.0), fov_y=40.0, resolution=resolution, **camera)
    return Scene(models=(BLOB,), instances=(Instance(model="blob"),), camera=cam)


def grow(mask: np.ndarray, pixels: int) -> np.ndarray:
    """``mask`` dilated by ``pixels`` in the Chebyshev metric (8-connected)."""
    out = mask.copy()
    for _ in range(pixels):
        step = out.copy()
        step[1:] |= out[:-1]
        step[:-1] |= out[1:]
        out = step.copy()
        step[:, 1:] |= out[:, :-1]
        step[:, :-1] |= out[:, 1:]
        out = step
    return out


def depth_edges(depth: np.ndarray, hit: np.ndarray, jump: float) -> np.ndarray:
    """Pixels next to a silhouette or to a depth step larger than ``jump`` between neighbours."""
    edge = grow(~hit, 1) & hit
    for axis in (0, 1):
        step = np.abs(np.diff(depth, axis=axis)) > jump
        pad = [(0, 0), (0, 0)]
        pad[axis] = (0, 1)
        edge |= np.pad(step, pad)
        pad[axis] = (1, 0)
        edge |= np.pad(step, pad)
    return edge


DIRECTIONS = [(1, 0.3, 0.2), (-0.4, 1, 0.3), (0.2, -0.5, -1), (-1, -0.2, 0.6), (0.6, 0.8, -0.7), (0.1, 0.2, 1)]


@pytest.mark.parametrize("distance", [1.6, 3.5, 9.0])
def test_coverage_matches_the_exact_silhouette(blob_points, distance):
    """At the one-splat-per-pixel target, from six directions and three distances (LOD levels 0 to 3 and the keep
    rates between them). Edge tolerance: pixels whose 8 neighbours include an exact miss may differ (the surface
    crosses them); every other pixel inside the exact silhouette is covered, every extra pixel lies within 2 pixels
    of it (a 2-pixel footprint, jittered, reaches 1.5 pixels out), and fewer than 3 % of edge pixels are holes."""
    edge_holes = edge_pixels = 0
    for direction in DIRECTIONS:
        scene = view(direction, distance)
        exact = sphere_trace(scene).hit
        gb = splat(blob_points, scene, seed=7)
        edge = grow(~exact, 1) & exact
        assert not np.any(exact & ~edge & ~gb.coverage), f"holes from {direction} at {distance} m"
        assert not np.any(gb.coverage & ~grow(exact, 2)), f"stray pixels from {direction} at {distance} m"
        edge_holes += int((edge & ~gb.coverage).sum())
        edge_pixels += int(edge.sum())
    assert edge_holes < 0.03 * edge_pixels


def test_depth_and_normals_agree_with_sphere_tracing(blob_points):
    """Two pixels away from silhouettes and depth steps (where a nearer splat's footprint overlaps the farther
    surface by design): view depth within a fraction of a voxel, normals within a few degrees, material as the
    field's."""
    voxel = BLOB.voxel_pitch()
    errors, angles, albedo = [], [], []
    for direction in DIRECTIONS:
        scene = view(direction, 1.6)
        exact = sphere_trace(scene)
        gb = splat(blob_points, scene, FrameSettings(jitter=False), seed=1)
        inner = exact.hit & ~grow(depth_edges(exact.depth, exact.hit, 4 * voxel), 2) & gb.coverage
        errors.append(np.abs(gb.depth - exact.depth)[inner] / voxel)
        cos = np.clip((gb.normal * exact.normal).sum(-1), -1, 1)[inner]
        angles.append(np.degrees(np.arccos(cos)))
        albedo.append(np.abs(gb.albedo - exact.albedo)[inner].max(-1))
    errors, angles, albedo = np.concatenate(errors), np.concatenate(angles), np.concatenate(albedo)
    assert len(errors) > 10000
    assert np.median(errors) < 0.1 and np.percentile(errors, 99) < 1.0
    assert np.median(angles) < 2.0 and np.percentile(angles, 95) < 10.0
    assert np.median(albedo) < 0.01 and np.percentile(albedo, 95) < 0.05


def test_same_seed_same_bits_and_seeds_differ(blob_points):
    scene = view((1, 0.3, 0.2), 3.0)
    a, b = splat(blob_points, scene, seed=3, frame=2), splat(blob_points, scene, seed=3, frame=2)
    for name in ("depth", "normal", "albedo", "roughness", "instance", "point", "coverage"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    c = splat(blob_points, scene, seed=4, frame=2)
    assert not np.array_equal(a.point, c.point)


@pytest.mark.parametrize("target", [(0.0, 0.0, 0.0), (0.9, 0.0, 0.0)])  # whole, and half off screen
def test_culling_is_conservative_and_removes_something(blob_points, target):
    """Culling changes no pixel (the kernel's per-point tests would reject what it drops), and it does drop
    clusters: the far side of the blob faces away, and half of it is off screen in the second view."""
    scene = view((1, 0.3, 0.2), 1.6)
    scene = scene.model_copy(update={"camera": scene.camera.model_copy(update={"target": target})})
    culled = splat(blob_points, scene, FrameSettings(), seed=2)
    every = splat(blob_points, scene, FrameSettings(cull=False), seed=2)
    for name in ("depth", "normal", "albedo", "instance", "point", "coverage"):
        assert np.array_equal(getattr(culled, name), getattr(every, name)), name
    assert every.stats["visible_clusters"] == every.stats["cluster_pairs"]
    assert culled.stats["visible_clusters"] < 0.8 * every.stats["visible_clusters"]


def test_gbuffer_carries_ids_and_material(blob_points, tmp_path):
    scene = view((1, 0.3, 0.2), 2.0)
    gb = splat(blob_points, scene)
    assert np.all((gb.instance == 0) == gb.coverage) and np.all((gb.point == NO_ID) == ~gb.coverage)
    assert gb.point[gb.coverage].max() < blob_points.point_total
    other = splat(blob_points, scene, seed=1)
    write_frames(Frames([gb, other], frame_meta(scene, blob_points, FrameSettings(), 0, 2, 0)), tmp_path)
    frames = read_frames(tmp_path)
    (first, second), meta = frames.channels(), frames.meta
    assert meta["runs"] == 2 and meta["frame"] == 0 and frames.source == str(tmp_path)
    assert first["point"].dtype == np.uint32 and np.array_equal(first["point"], gb.point)
    assert np.allclose(first["Z"], gb.depth) and np.allclose(first["N.Y"], gb.normal[..., 1])
    assert np.array_equal(second["coverage"] > 0, other.coverage)
    assert all(np.array_equal(a, b) for a, b in zip(first.values(), gb.channels().values(), strict=True))


def test_instances_with_rigid_transforms_and_motion(blob_points):
    """Two placed instances, one moving, agree with tracing each at its pose for that frame's time."""
    cam = Camera(position=(0.5, 1.2, 4.0), target=(0, 0.2, 0), fov_y=40.0, resolution=(160, 96))
    instances = (
        Instance(model="blob", translation=(-0.7, 0, 0), rotation=(0.92388, 0, 0.38268, 0), scale=0.8),
        Instance(
            model="blob",
            translation=(0.7, 0.3, 0),
            scale=0.6,
            motion=Motion(linear=(0.0, 0.3, 0.0), angular=(0, 2.0, 0)),
        ),
    )
    scene = Scene(models=(BLOB,), instances=instances, camera=cam)
    settings = FrameSettings(jitter=False, frame_dt=0.1)
    gb = splat(blob_points, scene, settings, frame=5)
    exact = sphere_trace(scene, time=0.5)
    assert not np.any(exact.hit & ~gb.coverage)
    both = exact.hit & gb.coverage & ~grow(~exact.hit, 2)
    assert np.mean(gb.instance[both] == exact.instance[both]) > 0.99
    moved = sphere_trace(scene, time=0.0).instance == 1
    assert np.mean(gb.instance[moved] == 1) < 0.9  # frame 5 is not frame 0: the moving instance has moved


def test_instance_pose_is_the_closed_form():
    inst = Instance(
        model="m", translation=(1, 2, 3), scale=2.0, motion=Motion(linear=(0.5, 0, 0), angular=(0, np.pi, 0))
    )
    pose = instance_pose(inst, 0.5)  # a quarter turn about y: x → -z
    np.testing.assert_allclose(pose.apply(np.array([[1.0, 0, 0]])), [[1.25 + 0, 2, 3 - 2.0]], atol=1e-12)
    np.testing.assert_allclose(axis_angle_matrix(np.zeros(3)), np.eye(3))


def test_thin_lens_blurs_by_the_circle_of_confusion():
    """A small ball far behind the focus plane spreads, over many frames, to its radius plus the circle of
    confusion ``A |1 - F / z| f_px / F``; in focus it stays as sharp as a pinhole."""
    ball = Model(name="ball", edits=(Ellipsoid(radii=(0.05,) * 3),), resolution=32)
    points = SplatScene.of({"ball": build_lods(ball)})
    z, focus, aperture = 4.0, 2.0, 0.1

    def spread(**lens):
        cam = Camera(position=(0, 0, z), target=(0, 0, 0), fov_y=20.0, resolution=(96, 96), **lens)
        scene = Scene(models=(ball,), instances=(Instance(model="ball"),), camera=cam)
        hits = sum(splat(points, scene, seed=1, frame=f).coverage.astype(float) for f in range(24))
        ys, xs = np.nonzero(hits)
        f_px = 96 / (2 * np.tan(np.radians(10)))
        return np.hypot(xs + 0.5 - 48, ys + 0.5 - 48).max(), f_px

    sharp, f_px = spread()
    blurred, _ = spread(type="thin_lens", aperture_radius=aperture, focus_distance=focus)
    focused, _ = spread(type="thin_lens", aperture_radius=aperture, focus_distance=z)
    coc = aperture * abs(1 - focus / z) * f_px / focus
    assert coc > 5 and abs((blurred - sharp) - coc) < 2.0
    assert abs(focused - sharp) < 1.5


def test_splat_density_is_continuous_across_lod_levels(blob_points):
    """Kept splats per covered pixel change smoothly with distance, across the level switches."""
    ratios = []
    for distance in np.geomspace(1.5, 12.0, 10):
        gb = splat(blob_points, view((1, 0.3, 0.2), distance), seed=2)
        ratios.append(gb.stats["splats"] / gb.stats["covered_pixels"])
    ratios = np.array(ratios)
    assert ratios.max() / ratios.min() < 3.0 and np.all(np.abs(np.diff(np.log(ratios))) < np.log(1.6))


def test_camera_frame_projection_is_the_splatters(blob_points):
    """A point's splat lands on the pixel the shared camera projects it to."""
    tiny = Model(name="dot", edits=(Ellipsoid(radii=(0.01,) * 3, translation=(0.3, 0.1, 0.0)),), resolution=16)
    points = SplatScene.of({"dot": build_lods(tiny)})
    cam = Camera(position=(0.2, 0.5, 3.0), target=(0, 0, 0), fov_y=30.0, resolution=(64, 48))
    scene = Scene(models=(tiny,), instances=(Instance(model="dot"),), camera=cam)
    gb = splat(points, scene, FrameSettings(jitter=False, footprint=1))
    x, y, _ = CameraFrame.of(cam).project(np.array([[0.3, 0.1, 0.0]]))
    ys, xs = np.nonzero(gb.coverage)
    assert np.all(np.abs(xs + 0.5 - x[0]) <= 1.0) and np.all(np.abs(ys + 0.5 - y[0]) <= 1.0)


def test_nothing_to_draw_gives_an_empty_gbuffer(blob_points):
    """A view away from every model, a model carved away whole, and a view of 10⁻⁶° (its clusters pass the
    culling, and no splat lands in a pixel: once a Dr.Jit size error in the gap fill and the resolve) draw nothing
    and say so."""
    away = view((1, 0.3, 0.2), 3.0).model_copy(
        update={"camera": Camera(position=(0, 0, 3), target=(0, 0, 6), resolution=(32, 24))}
    )
    gb = splat(blob_points, away)
    assert not gb.coverage.any() and gb.stats["splats"] == 0 and np.all(gb.point == NO_ID)
    carved = Model(
        name="carved", edits=(Ellipsoid(radii=(0.2,) * 3), Ellipsoid(radii=(0.4,) * 3, op="subtract")), resolution=16
    )
    scene = Scene(models=(carved,), instances=(Instance(model="carved"),), camera=Camera(resolution=(32, 24)))
    gb = splat(SplatScene.of({"carved": build_lods(carved)}), scene)
    assert not gb.coverage.any() and gb.stats["group_pairs"] == 0
    narrow = view((1, 0.3, 0.2), 3.0, resolution=(32, 24)).model_copy(update={"camera": Camera(
        position=(3.0, 0.9, 0.6), target=(0.0, 0.0, 0.0), fov_y=1e-6, resolution=(32, 24))})  # fmt: skip
    for settings in (FrameSettings(), FrameSettings(fill_gaps=False)):
        gb = splat(blob_points, narrow, settings)
        assert gb.stats["visible_clusters"] > 0 and not gb.coverage.any() and np.all(gb.point == NO_ID)


def test_gap_fill_is_its_rule_stated_per_empty_pixel():
    """The scatter from covered pixels equals the rule read from the empty pixel's side: an empty pixel whose two
    neighbours across it on some axis are covered at depths within GAP_DEPTH_PIXELS pixel widths takes the
    nearest such key."""
    rng = np.random.default_rng(5)
    h, w = 40, 56
    depth = np.where(rng.random((h, w)) < 0.5, 2.0, 2.3).astype(np.float32)  # two surfaces: steps stay open
    depth += rng.random((h, w)).astype(np.float32) * 1e-3
    keys = (depth.view(np.uint32).astype(np.uint64) << np.uint64(32)) | np.arange(h * w, dtype=np.uint64).reshape(h, w)
    keys[rng.random((h, w)) < 0.35] = EMPTY
    scene = view((1, 0.3, 0.2), 3.0, resolution=(w, h))
    v = View.of(scene, FrameSettings(), 0, 0)
    got = fill_gaps(dr_u64(keys.reshape(-1)), v, (w, h)).numpy().reshape(h, w)
    f_px = float(v.f_px[0])
    want = keys.copy()
    for y in range(h):
        for x in range(w):
            if keys[y, x] != EMPTY:
                continue
            for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
                ya, xa, yb, xb = y - dy, x - dx, y + dy, x + dx
                if not (0 <= xa < w and 0 <= xb < w and 0 <= ya < h and 0 <= yb < h):
                    continue
                a, b = keys[ya, xa], keys[yb, xb]
                if a == EMPTY or b == EMPTY:
                    continue
                za, zb = (np.uint32(k >> np.uint64(32)).view(np.float32) for k in (a, b))
                if abs(za - zb) < GAP_DEPTH_PIXELS * min(za, zb) / f_px:
                    want[y, x] = min(want[y, x], a, b)
    assert np.array_equal(got, want) and np.sum(want != keys) > 20


def dr_u64(values: np.ndarray):
    import drjit as dr

    from shared_scene.backend import array_module

    out = array_module().UInt64(values)
    dr.eval(out)
    return out


def test_keep_window_keeps_each_point_at_its_rate_and_a_stratified_set():
    """Over uniform window starts, each rank is kept with probability r, the kept count averages r · count, and
    one frame's kept points (stored in bit-reversed order) leave no gap along the cluster's run longer than 4 / r."""
    from shared_scene.backend import array_module

    m = array_module()
    count, rate, starts = 256, 0.3, 4096
    u = (np.arange(starts) + 0.5) / starts
    first, lead, length = (
        np.asarray(a.numpy()) for a in keep_window(m.Float(u), m.UInt32(np.full(starts, count)), m.Float(rate))
    )
    j = np.arange(count)
    kept = (lead[:, None] + j[None, :] < rate * count) & (j[None, :] < length[:, None])
    assert np.all(kept.sum(1) <= length) and np.all(length <= np.ceil(rate * count) + 1)
    rank = (first[:, None] + j[None, :]) % count
    hits = np.zeros(count)
    np.add.at(hits, rank[kept], 1)
    assert np.allclose(hits / starts, rate, atol=1.5 / starts)  # the starts lie on a grid of count / starts ranks
    assert abs(kept.sum(1).mean() - rate * count) < count / starts
    along = np.array([int(f"{r:08b}"[::-1], 2) for r in range(count)])  # stored rank → place along the run
    for s in range(0, starts, 97):
        places = np.sort(along[rank[s][kept[s]]])
        gaps = np.diff(np.concatenate([places, [places[0] + count]]))
        assert gaps.max() <= 4 / rate

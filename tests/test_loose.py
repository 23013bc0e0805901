"""The loose splatter (realtime.loose) and the seeds both sides share (shared_scene.splat_seeds), against closed
forms: a single splat's coverage against its brush's alpha, no holes at any projected size, stable seeds."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
from test_scene_format import BASE, expect

from realtime.frames import build_points
from realtime.gbuffer import NO_ID
from realtime.loose.kernel import LOOSE
from realtime.settings import FrameSettings
from realtime.splat import SplatScene, splat
from shared_scene.camera import CameraFrame
from shared_scene.field import evaluate
from shared_scene.motion import instance_pose
from shared_scene.primitives import Ellipsoid
from shared_scene.scene import Camera, Instance, Model, Scene
from shared_scene.splat_seeds import seeds_of, stratified, surface_positions
from shared_scene.splat_style import LooseStyle, SplatLayer, brush_alpha

CENTRE = np.array([0.4, 0.4, 0.4])  # the middle of the first cell of a grid of 0.8 m from the origin
EXACT = FrameSettings(jitter=False, fill_gaps=False)


def one_splat(brush, size, distance, resolution=(96, 96), style=None, folder=Path("."), instance=None, lit=False):
    """A ball that yields one seed (spacing 64 voxels = 0.8 m, the ball inside one cell), its splat facing the
    camera, which looks straight at the seed's world position from ``distance`` along z (with ``lit``, along the
    seed's normal, so its shading faces the camera): (scene, packed points, seed position). ``style`` (with
    ``brush``'s or its own texture, read from ``folder``) replaces the size and brush; ``instance`` the unmoved
    instance."""
    ball = Ellipsoid(radii=(0.1,) * 3, translation=tuple(CENTRE))
    style = (style or LooseStyle(brush=brush)).model_copy(update={"spacing": 64.0, "size": size, "orient": "camera"})
    model = Model(name="ball", edits=(ball,), resolution=16, style=style)
    instance = instance or Instance(model="ball")
    probe = Scene(models=(model,), instances=(instance,), camera=Camera(position=(0, 0, 3)))
    points = SplatScene.of(build_points(probe, folder=folder))
    assert points.loose.count == 1
    local = np.array([c.numpy()[0] for c in points.loose.position], dtype=np.float64)
    pose = instance_pose(instance, 0.0)
    seed = pose.apply(local[None, :])[0]
    normal = np.array([c.numpy()[0] for c in points.loose.normal], dtype=np.float64) @ pose.rotation.T
    eye = seed + distance * (normal if lit else np.array([0.0, 0.0, 1.0]))
    cam = Camera(position=tuple(eye), target=tuple(seed), fov_y=40.0, resolution=resolution)
    return probe.model_copy(update={"camera": cam}), points, seed


def sample_pixels(scene: Scene, points: SplatScene, seed: np.ndarray, k: int):
    """Pixel (x, y) of each of the k × k samples of the one splat, in the kernel's order (row-major over (a, b)),
    from the camera frame's own projection; and each sample's distance to the nearest pixel edge."""
    frame = CameraFrame.of(scene.camera)
    side = float(points.loose.size.numpy()[0])
    angle = float(points.loose.angle.numpy()[0])
    right, up = np.asarray(frame.right), np.asarray(frame.up)
    axis_u = (np.cos(angle) * right + np.sin(angle) * up) * side / 2
    axis_v = (np.cos(angle) * up - np.sin(angle) * right) * side / 2
    b, a = np.divmod(np.arange(k * k), k)
    su, sv = (a + 0.5) / k * 2 - 1, (b + 0.5) / k * 2 - 1
    world = seed + su[:, None] * axis_u + sv[:, None] * axis_v
    x, y, _ = frame.project(world)
    edge = np.minimum(np.abs(x - np.round(x)), np.abs(y - np.round(y)))
    return np.floor(x).astype(int), np.floor(y).astype(int), edge


def cell_alpha(brush: str, k: int, n: int = 16) -> np.ndarray:
    """Each of the k × k cells' mean alpha by an n × n midpoint rule (row-major over (a, b))."""
    t = (np.arange(n) + 0.5) / n
    b, a = np.divmod(np.arange(k * k), k)
    u = (a[:, None, None] + t[None, None, :]) / k
    v = (b[:, None, None] + t[None, :, None]) / k
    return brush_alpha(brush, *np.broadcast_arrays(u, v)).mean(axis=(1, 2))


def test_a_splats_coverage_converges_to_its_brushs_alpha_as_1_over_k():
    """One camera-facing soft disc of about 20 pixels: over K runs each pixel's mean coverage is ``max_j α_j`` over
    the samples that land in it (α_j the brush's mean over the sample's cell, by an independent quadrature: one
    uniform number per seed and pixel), within 5 standard errors everywhere, and its squared error falls as 1/K."""
    scene, points, seed = one_splat("soft_disc", 0.15, 1.0)
    f_px = scene.camera.resolution[1] / (2 * np.tan(np.radians(20.0)))
    k = 1 << int(np.ceil(np.log2(np.sqrt(2) * 0.15 * f_px / 1.0)))
    x, y, edge = sample_pixels(scene, points, seed, k)
    w, h = scene.camera.resolution
    expected = np.zeros((h, w))
    np.maximum.at(expected, (y, x), cell_alpha("soft_disc", k))
    doubtful = np.zeros((h, w), dtype=bool)
    doubtful[y[edge < 1e-3], x[edge < 1e-3]] = True  # a sample this close to a pixel edge may round either way

    def mean_coverage(runs: int, first: int) -> np.ndarray:
        return np.mean([splat(points, scene, EXACT, seed=first + r).coverage for r in range(runs)], axis=0)

    few, many = mean_coverage(16, 0), mean_coverage(64, 100)
    sigma = np.sqrt(expected * (1 - expected) / 64) + 1e-3
    assert (expected > 0.05).sum() > 200
    assert np.all(np.abs(many - expected)[~doubtful] < 5 * sigma[~doubtful])
    mse_few, mse_many = (np.mean(((m - expected) ** 2)[~doubtful]) for m in (few, many))
    assert 2.5 < mse_few / mse_many < 6.5, "the error of a K-run mean falls as 1/K"


@pytest.mark.parametrize("distance", [40.0, 8.0, 2.0, 0.6, 0.25])
def test_the_mini_cloud_has_no_holes_at_any_projected_size(distance):
    """A square brush (α = 1) turned by its seed's angle, from under a pixel to 3/4 of the frame: every pixel whose
    four corners lie inside the projected square is covered, none beyond half a sample's footprint and a pixel of
    it is; a splat under a pixel covers one pixel."""
    scene, points, seed = one_splat("square", 0.1, distance)
    gb = splat(points, scene, EXACT, seed=4)
    frame = CameraFrame.of(scene.camera)
    side = float(points.loose.size.numpy()[0])
    angle = float(points.loose.angle.numpy()[0])
    pixels = side * frame.height / (2 * frame.tan_half_fov * distance)
    if pixels < 0.7:
        assert gb.coverage.sum() == 1
        return
    w, h = scene.camera.resolution
    cx, cy, _ = frame.project(seed[None, :])
    ys, xs = np.mgrid[0:h, 0:w]

    def inside(px, py, margin):
        dx, dy = px - cx[0], -(py - cy[0])  # the splat's axes in screen space (y up)
        u = np.cos(angle) * dx + np.sin(angle) * dy
        v = np.cos(angle) * dy - np.sin(angle) * dx
        return (np.abs(u) <= pixels / 2 + margin) & (np.abs(v) <= pixels / 2 + margin)

    corners = [inside(xs + ox, ys + oy, 0.0) for ox in (0, 1) for oy in (0, 1)]
    full = np.all(corners, axis=0)
    footprint = max(1, int(np.ceil(np.sqrt(2) * pixels / 64)))
    assert full.sum() > 0.5 * pixels**2 - 4 * pixels and np.all(gb.coverage[full]), f"holes at {pixels:.1f} px"
    assert not np.any(gb.coverage & ~inside(xs + 0.5, ys + 0.5, footprint / 2 + 1.0)), "pixels beyond the splat"


def two_models(style_b: LooseStyle | None) -> Scene:
    """Two balls far apart on screen, the second with ``style_b``."""
    a = Model(name="a", edits=(Ellipsoid(radii=(0.3,) * 3, translation=(-0.6, 0, 0)),), resolution=32)
    b = Model(name="b", edits=(Ellipsoid(radii=(0.3,) * 3, translation=(0.6, 0, 0)),), resolution=32, style=style_b)
    cam = Camera(position=(0, 0, 3), target=(0, 0, 0), fov_y=45, resolution=(128, 72))
    return Scene(models=(a, b), instances=(Instance(model="a"), Instance(model="b")), camera=cam)


def test_same_seed_same_bits_and_a_model_made_loose_changes_only_itself():
    """Two draws with one seed are equal bit for bit and another seed differs; making model b loose leaves every
    pixel of model a as it was, and b's pixels carry loose ids (``LOOSE | seed``)."""
    tight, loose = two_models(None), two_models(LooseStyle(spacing=3.0, size=0.08, brush="dab", tint_jitter=0.3))
    tight_points, loose_points = SplatScene.of(build_points(tight)), SplatScene.of(build_points(loose))
    first, again = (splat(loose_points, loose, FrameSettings(), seed=3, frame=1) for _ in range(2))
    other = splat(loose_points, loose, FrameSettings(), seed=4, frame=1)
    for name in ("depth", "normal", "albedo", "point", "coverage"):
        assert np.array_equal(getattr(first, name), getattr(again, name)), name
    assert not np.array_equal(first.coverage, other.coverage)
    before = splat(tight_points, tight, FrameSettings(), seed=3, frame=1)
    on_a = before.instance == 0
    assert on_a.sum() > 150 and np.array_equal(first.instance == 0, on_a)
    for name in ("depth", "normal", "albedo", "point"):
        assert np.array_equal(getattr(first, name)[on_a], getattr(before, name)[on_a]), name
    on_b = first.instance == 1
    assert on_b.sum() > 100 and np.all(first.point[on_b] & LOOSE) and np.all(first.point[on_b] != NO_ID)


def test_seeds_are_the_stratified_surface_points_and_layers_sit_inside():
    """Brute force: each seed is, of the surface points in its cell of ``spacing`` voxels, the nearest to the cell's
    centre, one per occupied cell; an inner layer repeats every seed ``inset`` voxels inside along its normal, its
    albedo times its tint; sizes and tints stay within their jitter."""
    model = Model(name="ball", edits=(Ellipsoid(radii=(0.3, 0.2, 0.25)),), resolution=32)
    field, _ = evaluate(model)
    style = LooseStyle(
        spacing=3.0, size=0.1, size_jitter=0.5, tint_jitter=0.1, layers=(SplatLayer(inset=2.0, tint=(0.5, 0.5, 1.0)),)
    )
    seeds = seeds_of(field, style)
    position, _, _, _ = surface_positions(field)
    cell = 3.0 * field.voxel_size
    grid = np.floor(position / cell).astype(int)
    occupied = {tuple(g) for g in grid}
    outer = seeds.layer == 0
    assert outer.sum() == len(occupied) == len(stratified(position, cell))
    for p in seeds.position[outer][::7]:
        g = np.floor(p / cell).astype(int)
        mine = np.all(grid == g, axis=1)
        distance = np.linalg.norm(position[mine] - (g + 0.5) * cell, axis=1)
        assert np.isclose(np.linalg.norm(p - (g + 0.5) * cell), distance.min())
    inner = seeds.layer == 1
    h = field.voxel_size
    assert np.allclose(seeds.position[inner], seeds.position[outer] - 2.0 * h * seeds.normal[outer])
    assert np.all((seeds.size >= 0.05 - 1e-12) & (seeds.size <= 0.15 + 1e-12))
    ratio = seeds.albedo[inner] / np.maximum(seeds.albedo[outer], 1e-12)
    assert np.all(ratio[:, 2] > ratio[:, 0])  # the inner layer's blue tint, whatever each seed's own jitter


def test_a_bad_style_names_its_field(tmp_path):
    """A loose style's fields are validated as every other field of the scene file."""

    def loose(**style):
        return lambda d: d["models"][0].update(style={"kind": "loose", **style})

    expect(tmp_path, loose(spacing=0.5), "models[0].style.spacing", ">= 1")
    expect(tmp_path, loose(brush="pencil"), "models[0].style.brush", "disc")
    expect(tmp_path, loose(layers=[{"inset": -1}]), "models[0].style.layers[0].inset", ">= 0")
    assert copy.deepcopy(BASE)["models"][0].get("style") is None


def test_the_reference_is_the_same_splats_and_its_coverage_the_realtime_mean():
    """The ground truth's squares are the realtime seeds (count, centres, sizes, from both sides' outputs), and the
    mean of the realtime coverage over runs is the reference's (the fraction of each pixel's rays its mask stops)
    within the noise of both but for 1 % of the pixels (5 standard errors, binomial: two seeds give no variance to
    trust), over 3 % and within 12 % in total (:mod:`realtime.loose`: ``max α`` of a pixel's samples against the
    mean, +3.6 % inside; a pixel the edge crosses covered as if filled: +11 % in all, measured)."""
    from offline import ReferenceSettings, render_reference
    from offline.splats import splat_mesh

    scene, points, seed = one_splat("soft_disc", 0.3, 1.0, resolution=(48, 48))
    mesh, *_, seeds = splat_mesh(scene.models[0], scene.camera)
    assert seeds.count == points.loose.count == len(mesh.vertices) // 4
    assert np.allclose(mesh.vertices.reshape(-1, 4, 3).mean(1), seed, atol=1e-6)
    side = np.linalg.norm(mesh.vertices[1] - mesh.vertices[0])
    assert np.isclose(side, points.loose.size.numpy()[0], rtol=1e-6)
    spp, seeds_, runs = 64, 2, 96
    reference = render_reference(scene, ReferenceSettings(spp=spp, seeds=seeds_, mesh_factor=1.0), Path("."))
    coverage = reference.aovs.coverage
    realtime = np.mean([splat(points, scene, EXACT, seed=r).coverage for r in range(runs)], axis=0)
    drawn = coverage + realtime > 0
    sigma = np.sqrt(coverage * (1 - coverage) / (spp * seeds_) + realtime * (1 - realtime) / runs) + 1e-3
    assert drawn.sum() > 200
    assert np.mean(np.abs(realtime - coverage)[drawn] > 5 * sigma[drawn]) < 0.01
    assert 1.03 < realtime.sum() / coverage.sum() < 1.12


def test_taa_averages_a_loose_splats_coverage_and_scores_it_against_the_reference():
    """16 frames × 2 runs of one soft disc about 40 pixels across with ``taa_coverage``: with TAA off, and on the
    first frame (no history), the resolved coverage is the gbuffer's, bit for bit; through TAA its noise across the
    runs falls to under 2/5 of the first frame's (the frames it averages; measured: 1/9 in the variance mode, 0.31
    in the geometric, whose temporal clip keeps some), and against the reference's coverage its MSE is bias² +
    noise. The coverage is timed apart from TAA's own (``taa_coverage``)."""
    from comparisons.temporal import coverage_convergence
    from offline import ReferenceSettings, render_reference
    from realtime.sequence import render_sequence

    scene, _, _ = one_splat("soft_disc", 0.3, 1.0, resolution=(48, 48), lit=True)
    reference = render_reference(scene, ReferenceSettings(spp=64, seeds=2, mesh_factor=1.0), Path("."))
    truth = (np.stack([reference.aovs.coverage] * 16), np.stack([reference.aov_variance.coverage] * 16))
    off = list(render_sequence(scene, FrameSettings(taa="off", taa_coverage=True), 3, 2))
    for frame in off:
        for k in range(2):
            assert np.array_equal(frame.coverage[k], frame.gbuffers[k].coverage.astype(np.float32))
    for mode in ("variance", "geometric"):
        frames = list(render_sequence(scene, FrameSettings(taa=mode, taa_coverage=True), 16, 2))
        assert all("taa_coverage" in f.timing_ms[0] and "taa" in f.timing_ms[0] for f in frames)
        assert all(np.array_equal(frames[0].coverage[k], frames[0].gbuffers[k].coverage) for k in range(2))
        runs = np.stack([f.coverage for f in frames]).swapaxes(0, 1)
        curves = coverage_convergence(runs, *truth)
        assert np.allclose(curves["bias2"] + curves["noise"], curves["mse"])
        assert curves["noise"][-1] < 0.4 * curves["noise"][0], mode

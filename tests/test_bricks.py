"""The brick engine (realtime.bricks) against exact sphere tracing of the same field, and its switch in the frame."""

from __future__ import annotations

import numpy as np
import pytest
from test_splat import depth_edges, grow

from realtime import FrameSettings, render_frames
from realtime.bricks.atlas import RANGE, STEPS, build_bricks, decode_distance
from realtime.bricks.engine import draw_bricks
from realtime.frames import build_points
from realtime.lod import build_lods
from realtime.splat import SplatScene
from shared_scene import builtin
from shared_scene.errors import ClaybenchError
from shared_scene.field import evaluate
from shared_scene.field.sparse import SAMPLES, sample_index
from shared_scene.primitives import Cuboid, Ellipsoid, Torus
from shared_scene.scene import Camera, Instance, Model, Scene
from shared_scene.trace import sphere_trace

BALL = Model(name="ball", edits=(Ellipsoid(radii=(0.5,) * 3, albedo=(0.7, 0.4, 0.2), roughness=0.6),), resolution=64)
CUBE = Model(
    name="cube",
    edits=(Cuboid(half_extents=(0.4,) * 3, rotation=(0.9, 0.2, 0.3, 0.1), albedo=(0.2, 0.5, 0.8)),),
    resolution=64,
)
TORUS = Model(name="torus", edits=(Torus(major_radius=0.5, minor_radius=0.02),), resolution=128)  # 2.1 voxels
# One voxel thick, tilted: untilted, the grid (laid from the model's bounds) would put both faces on sample planes,
# where the sampled field is 0 and nowhere negative, for either engine.
SLAB = Model(
    name="slab", edits=(Cuboid(half_extents=(0.5, 0.01, 0.5), rotation=(0.99, 0.1, 0.0, 0.05)),), voxel_size=0.02
)
DIRECTIONS = [(1, 0.3, 0.2), (-0.4, 1, 0.3), (0.2, -0.5, -1), (0.6, 0.8, -0.7)]


def view(model: Model, direction, distance: float, resolution=(96, 72)) -> Scene:
    """``model`` seen from ``distance`` along ``direction``."""
    d = np.asarray(direction, dtype=np.float64)
    position = tuple(d / np.linalg.norm(d) * distance)
    cam = Camera(position=position, target=(0.0, 0.0, 0.0), fov_y=40.0, resolution=resolution)
    return Scene(models=(model,), instances=(Instance(model=model.name),), camera=cam)


def near_silhouette(hit: np.ndarray, pixels: int) -> np.ndarray:
    """The hit pixels within ``pixels`` of a miss, the frame's outside taken as its border pixel (a silhouette that
    leaves the frame stays one)."""
    padded = np.pad(hit, pixels, mode="edge")
    return (grow(~padded, pixels) & padded)[pixels:-pixels, pixels:-pixels]


@pytest.fixture(scope="module")
def bricks():
    """Each test model's points and bricks, every level."""
    return {m.name: SplatScene.of({m.name: build_lods(m, bricks=True)}) for m in (BALL, CUBE, TORUS, SLAB)}


@pytest.mark.parametrize("model", [BALL, CUBE], ids=["ball", "cube"])
def test_depth_normals_and_silhouette_against_the_exact_field(bricks, model):
    """From four directions, near (level 0) and far (the coarser levels): no hole inside the exact silhouette but
    within three pixels of its edge (the sampled field rounds the cube's edges by about a voxel, a pixel here, which
    a grazing view stretches), no
    pixel outside it grown by one; away from edges the depth within 0.1 voxel at the median and the normals within
    the trilinear gradient's error (a degree or two)."""
    points, voxel = bricks[model.name], model.voxel_pitch()
    errors, angles, levels = [], [], set()
    for direction in DIRECTIONS:
        for distance in (1.6, 6.0):
            scene = view(model, direction, distance)
            exact = sphere_trace(scene)
            gb = draw_bricks(points.bricks, scene, FrameSettings(jitter=False), seed=3)
            edge = near_silhouette(exact.hit, 3)
            assert not np.any(exact.hit & ~edge & ~gb.coverage), f"holes from {direction} at {distance} m"
            assert not np.any(gb.coverage & ~grow(exact.hit, 1)), f"stray pixels from {direction} at {distance} m"
            levels |= set(points.bricks.level.numpy()[gb.point[gb.coverage]].tolist())
            inner = exact.hit & ~grow(depth_edges(exact.depth, exact.hit, 4 * voxel), 2) & gb.coverage
            if distance < 2:
                errors.append(np.abs(gb.depth - exact.depth)[inner] / voxel)
                cos = np.clip((gb.normal * exact.normal).sum(-1), -1, 1)[inner]
                angles.append(np.degrees(np.arccos(cos)))
    errors, angles = np.concatenate(errors), np.concatenate(angles)
    assert len(errors) > 5000 and len(levels) >= 2, "both the finest level and a coarser one were drawn"
    assert np.median(errors) < 0.1 and np.percentile(errors, 99) < 0.5
    assert np.median(angles) < 2.0 and np.percentile(angles, 95) < 6.0


@pytest.mark.parametrize("model", [TORUS, SLAB], ids=["torus_2_voxels", "slab_1_voxel"])
def test_thin_features_are_found_not_stepped_over(bricks, model):
    """A torus of minor radius two voxels and a tilted slab one voxel thick (:data:`SLAB`), seen obliquely: every
    pixel inside the exact silhouette but its edge pixels is drawn."""
    for direction in ((0.3, 1.0, 0.4), (1.0, 0.5, -0.2)):
        scene = view(model, direction, 0.8 if model is TORUS else 2.0)
        exact = sphere_trace(scene)
        gb = draw_bricks(bricks[model.name].bricks, scene, FrameSettings(jitter=False))
        inner = exact.hit & ~near_silhouette(exact.hit, 1)
        assert inner.sum() > 80
        assert np.mean(gb.coverage[inner]) > 0.99, f"{model.name} from {direction}"
        assert not np.any(gb.coverage & ~grow(exact.hit, 1))


def test_same_seed_same_bits_and_a_lens_blurs(bricks):
    """Two draws with one seed are bit for bit equal; a thin lens moves pixels with the seed."""
    scene = view(BALL, DIRECTIONS[0], 1.6)
    a, b = (draw_bricks(bricks["ball"].bricks, scene, FrameSettings(), seed=5, frame=2) for _ in range(2))
    for name in ("depth", "normal", "albedo", "point", "coverage"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    lens = scene.model_copy(
        update={"camera": scene.camera.model_copy(update={"type": "thin_lens", "aperture_radius": 0.05,
                                                           "focus_distance": 1.0})}
    )  # fmt: skip
    c, d = (draw_bricks(bricks["ball"].bricks, lens, FrameSettings(), seed=s) for s in (1, 2))
    assert not np.array_equal(c.depth, d.depth)


def test_nothing_to_draw_gives_an_empty_valid_frame():
    """A model carved away whole has no bricks; its frame is empty, with NO_ID everywhere."""
    carved = Model(
        name="carved",
        edits=(Ellipsoid(radii=(0.3,) * 3), Cuboid(op="subtract", half_extents=(0.5,) * 3)),
        resolution=32,
    )
    points = SplatScene.of({"carved": build_lods(carved, bricks=True)})
    assert points.bricks.count == 0
    gb = draw_bricks(points.bricks, view(carved, DIRECTIONS[0], 2.0))
    assert not gb.coverage.any() and gb.stats["covered_pixels"] == 0


def test_distance_codes_lose_at_most_half_a_step():
    """Every sample within the codes' range decodes to within ``R h / 254`` of the field's distance; beyond it
    keeps its sign."""
    field, _ = evaluate(BALL, 48)
    level = build_bricks(field)
    h = field.voxel_size
    blocks = np.stack([c.numpy() for c in field.block], -1)
    index = {tuple(b): i for i, b in enumerate(blocks)}
    rows = np.array([index[tuple(b)] for b in level.block], dtype=np.uint32)
    s = np.arange(SAMPLES**3)
    x, y, z = s % SAMPLES, (s // SAMPLES) % SAMPLES, s // SAMPLES**2
    where = sample_index(np.repeat(rows, len(s)), np.tile(x, len(rows)), np.tile(y, len(rows)),
                         np.tile(z, len(rows)), field.block_count)  # fmt: skip
    exact = field.distance.numpy()[where]
    decoded = decode_distance(level.code, h).numpy()
    near = np.abs(exact) <= RANGE * h
    assert near.mean() > 0.5
    assert np.abs(decoded - exact)[near].max() <= RANGE * h / (2 * STEPS) * 1.001
    assert np.all(np.sign(decoded[~near]) == np.sign(exact[~near]))


def test_the_switch_lights_the_brick_gbuffer_with_every_stage(tmp_path):
    """``geometry="bricks"`` gives a frame with the splat's layers and EXR planes, lit, its gbuffer covering the
    exact silhouette but its edges; points built without bricks are refused by name."""
    scene = builtin.get("tiny").scaled(0.2)
    splat = render_frames(scene, FrameSettings())
    brick = render_frames(scene, FrameSettings(geometry="bricks"))
    assert set(brick.layers[0]) == set(splat.layers[0])
    assert set(brick.channels()[0]) == set(splat.channels()[0])
    exact = sphere_trace(scene).hit
    assert not np.any(exact & ~near_silhouette(exact, 1) & ~brick.runs[0].coverage)
    assert np.isfinite(brick.layers[0]["radiance"]).all() and brick.layers[0]["radiance"].max() > 0
    without = SplatScene.of(build_points(scene))
    with pytest.raises(ClaybenchError, match="FrameSettings.geometry"):
        render_frames(scene, FrameSettings(geometry="bricks"), points=without)


def test_a_tune_trial_draws_bricks_from_points_built_with_them():
    """A trial under ``geometry="bricks"`` draws from its problem's points built with bricks (held apart from the
    splatter's), and scores differently from the splatter's trial on the same problem."""
    from comparisons.modelled import ModelledReference
    from tuning import objective
    from tuning.objective import Problem

    scene = builtin.get("tiny").scaled(0.05)
    w, h = scene.camera.resolution
    grey = np.full((2, h, w, 3), 0.2)
    problem = Problem(scene, grey, grey * 1e-3, ModelledReference((), (), grey, grey * 1e-3), 2, 1)
    objective._POINTS.clear()
    splat = objective.evaluate(problem, FrameSettings())
    brick = objective.evaluate(problem, FrameSettings(geometry="bricks"))
    assert objective.problem_points(problem, bricks=True).packed.bricks is not None
    assert objective.problem_points(problem).packed.bricks is None
    assert np.isfinite(brick["relmse"]) and brick["relmse"] != splat["relmse"]


def test_compare_geometry_writes_one_table_of_both_paths_from_their_own_scores(tmp_path):
    """``claybench compare-geometry``: one row per path, each the numbers of that path's own ``scores.json`` and
    ``frame.json``, its C the in-run reference it prints; the brick gbuffer's silhouette is the exact one (no
    footprint), so it draws fewer extra pixels than the 2-pixel splats."""
    import json

    from typer.testing import CliRunner

    from claybench.cli import app

    out = tmp_path / "geometry"
    args = ["compare-geometry", "tiny", "--out", str(out), "--runs", "2", "--spp", "4", "--seeds", "2"]
    result = CliRunner().invoke(app, [*args, "--scale", "0.1", "--mesh-factor", "0.5"])
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "geometry_paths.json").read_text())
    rows = {r["path"]: r for r in doc["rows"]}
    assert set(rows) == {"splat", "bricks"} and (out / "geometry_paths.html").is_file()
    for path, row in rows.items():
        scores = json.loads((out / path / "scores.json").read_text())
        assert row["holes_percent"] == pytest.approx(100 * scores["geometry"]["mean"]["holes"])
        assert row["depth_median_voxels"] == pytest.approx(scores["geometry"]["mean"]["depth_voxels"]["median"])
        timing = json.loads((out / path / "realtime" / "frame.json").read_text())["timing_ms"]
        assert row["geometry_ms"] == pytest.approx(np.median([t["splat"] for t in timing]))
        assert row["geometry_C"] == pytest.approx(row["geometry_ms"] / row["C_ms"])
    assert rows["bricks"]["extra_percent"] < rows["splat"]["extra_percent"]
    assert "closer to the truth" in doc["verdict"] and "faster" in doc["verdict"]


def test_a_sequence_on_bricks_reprojects_its_history():
    """TAA over the brick gbuffer: a static scene's later frames reuse their history almost everywhere they are
    covered, and their resolved radiance is finite."""
    from realtime import render_sequence

    scene = builtin.get("seq_static").scaled(0.1)
    frames = list(render_sequence(scene, FrameSettings(geometry="bricks"), frames=3))
    last = frames[-1]
    covered = last.gbuffers[0].coverage
    assert covered.sum() > 100 and np.isfinite(last.resolved[0]["radiance"]).all()
    assert last.history[0][covered].mean() > 0.9


def test_the_gradient_cone_and_box_hold_every_active_voxels_gradient():
    """Brute force: at random points of every voxel whose quantised corners change sign, the trilinear gradient lies
    in its brick's cone and the voxel in its brick's box (:func:`realtime.bricks.atlas.surface_bounds`)."""
    field, _ = evaluate(CUBE, 40)
    level = build_bricks(field)
    d = level.code.numpy().reshape(-1, SAMPLES, SAMPLES, SAMPLES).astype(np.float64) - (STEPS + 1)  # z, y, x
    rng = np.random.default_rng(1)
    checked = 0
    for z, y, x in np.ndindex(4, 4, 4):
        corners = d[:, z : z + 2, y : y + 2, x : x + 2].reshape(len(d), 8)
        active = np.flatnonzero((corners < 0).any(1) & (corners >= 0).any(1))
        if not len(active):
            continue
        cell = np.array([x, y, z])
        assert np.all(level.cells_lo[active] <= cell) and np.all(cell < level.cells_hi[active])
        u = rng.random((len(active), 3))
        c = d[active][:, z : z + 2, y : y + 2, x : x + 2]  # (k, 2, 2, 2) z, y, x
        wx, wy, wz = (np.stack([1 - u[:, a], u[:, a]], 1) for a in range(3))  # (k, 2) linear weights
        gx = np.einsum("kzy,kz,ky->k", c[:, :, :, 1] - c[:, :, :, 0], wz, wy)
        gy = np.einsum("kzx,kz,kx->k", c[:, :, 1, :] - c[:, :, 0, :], wz, wx)
        gz = np.einsum("kyx,ky,kx->k", c[:, 1] - c[:, 0], wy, wx)
        g = np.stack([gx, gy, gz], 1)
        cos = (g * level.cone_axis[active]).sum(1) / np.maximum(np.linalg.norm(g, axis=1), 1e-12)
        assert np.all(cos >= level.cone_cos[active] - 1e-9)
        checked += len(active)
    assert checked > 1000 and np.mean(level.cone_cos > 0.5) > 0.5, "most of a cube's bricks have a tight cone"


@pytest.mark.parametrize("model", [BALL, CUBE], ids=["ball", "cube"])
def test_the_cull_removes_bricks_and_changes_no_pixel(bricks, model):
    """With the cull off every brick in the frame is marched; on, the bricks facing away are not, and the gbuffer is
    the same, bit for bit."""
    scene = view(model, DIRECTIONS[1], 1.6)
    on = draw_bricks(bricks[model.name].bricks, scene, FrameSettings(), seed=2)
    off = draw_bricks(bricks[model.name].bricks, scene, FrameSettings(cull=False), seed=2)
    assert on.stats["visible_bricks"] < 0.8 * off.stats["visible_bricks"]
    for name in ("depth", "normal", "albedo", "point", "coverage"):
        assert np.array_equal(getattr(on, name), getattr(off, name)), name


def test_compare_geometry_refuses_a_loose_model_before_any_work(tmp_path):
    """The brick engine draws surfaces: a scene with a loose model is refused by name, exit code 2, nothing
    written."""
    from typer.testing import CliRunner

    from claybench.cli import app

    out = tmp_path / "geometry"
    result = CliRunner().invoke(app, ["compare-geometry", "seq_loose", "--out", str(out)])
    assert result.exit_code == 2 and "'critter' is loose" in result.output
    assert not out.exists() or not any(out.iterdir())

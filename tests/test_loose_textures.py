"""A loose model's image brush (shared_scene.splat_brush): read and validated from the scene's folder, its alpha the
function Mitsuba's bitmap reads, its colour on both sides; and camera-facing splats on a rotated instance."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image
from test_loose import EXACT, one_splat
from test_scene_format import expect

from realtime.loose.brush import mini_clouds
from realtime.settings import FrameSettings
from realtime.splat import splat
from shared_scene.scene import Instance
from shared_scene.splat_brush import MAX_TEXTURE_SIDE, Brush, brush_of
from shared_scene.splat_style import LooseStyle


def textured(tmp_path, name: str = "brush.png"):
    """A scene mutation giving model 0 a loose style drawing ``name``."""
    return lambda d: d["models"][0].update(style={"kind": "loose", "texture": name})


def test_a_bad_texture_names_its_file_and_field(tmp_path):
    """A texture must name a .png inside the scene's folder that exists and is a readable PNG of at most
    MAX_TEXTURE_SIDE texels a side, with alpha or grey: each refusal names the scene file and the field."""
    field = "models[0].style.texture"
    expect(tmp_path, textured(tmp_path, "brush.jpg"), field, "must name a .png file")
    expect(tmp_path, textured(tmp_path, "../brush.png"), field, "inside the scene file's folder")
    expect(tmp_path, textured(tmp_path), field, "not found")
    (tmp_path / "brush.png").write_bytes(b"\x89PNG\r\n\x1a\n not really")
    expect(tmp_path, textured(tmp_path), field, "not a readable PNG")
    Image.new("RGB", (8, 8), (255, 0, 0)).save(tmp_path / "brush.png")
    expect(tmp_path, textured(tmp_path), field, "without an alpha channel")
    Image.new("RGB", (8, 8)).save(tmp_path / "brush.png", format="JPEG")
    expect(tmp_path, textured(tmp_path), field, "textures are PNG images")
    Image.new("L", (MAX_TEXTURE_SIDE + 1, 4)).save(tmp_path / "brush.png")
    expect(tmp_path, textured(tmp_path), field, f"at most {MAX_TEXTURE_SIDE} a side")
    full = tmp_path / "full.png"
    Image.new("RGBA", (64, 64), (10, 20, 30, 40)).save(full)
    full.write_bytes(full.read_bytes()[:60])  # truncated after the header
    expect(tmp_path, textured(tmp_path, "full.png"), field, "not a readable PNG")


def test_the_command_line_refuses_a_missing_texture_with_exit_code_2(tmp_path):
    """`claybench frame` on a scene whose texture is missing: one message naming the file and the field, exit code
    2, no traceback, nothing written."""
    from test_scene_format import BASE
    from typer.testing import CliRunner

    from claybench.cli import app

    doc = json.loads(json.dumps(BASE))
    textured(tmp_path)(doc)
    (tmp_path / "scene.json").write_text(json.dumps(doc))
    out = tmp_path / "frame"
    result = CliRunner().invoke(app, ["frame", str(tmp_path / "scene.json"), "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert "models[0].style.texture" in result.output and "not found" in result.output
    assert "Traceback" not in result.output and not out.exists()


def test_an_image_reads_as_mitsubas_bitmap_reads_it():
    """The alpha and colour of an image brush (:meth:`Brush.alpha`, :meth:`Brush.colour`) at random (u, v) equal
    Mitsuba's own ``bitmap`` texture of the same texels (bilinear, clamped, row 0 at v = 0), which the ground
    truth's mask and BSDF read; the realtime's device lookup (:meth:`LooseScene.colour`) equals it too."""
    import drjit as dr
    import mitsuba as mi

    from offline.splats import brush_bitmap
    from offline.variant import mitsuba_variant
    from realtime.loose.scene import LooseScene
    from shared_scene.splat_seeds import Seeds

    mitsuba_variant()
    rng = np.random.default_rng(5)
    brush = Brush("random.png", rng.uniform(0, 1, (5, 7, 4)))
    u, v = rng.uniform(-0.1, 1.1, 400), rng.uniform(-0.1, 1.1, 400)
    si = dr.zeros(mi.SurfaceInteraction3f, len(u))
    si.uv = mi.Point2f(u.astype(np.float32), v.astype(np.float32))
    alpha = mi.load_dict(brush_bitmap(brush)).eval_1(si).numpy()
    colour = np.stack([c.numpy() for c in mi.load_dict(brush_bitmap(brush, colour=True)).eval(si)], -1)
    assert np.allclose(alpha, brush.alpha(u, v), atol=1e-5)
    assert np.allclose(colour, brush.colour(u, v), atol=1e-5)
    seeds = Seeds(*(np.zeros((1, 3)),) * 3, np.zeros(1), np.ones(1), np.zeros(1), np.zeros(1), *(np.eye(3)[:1],) * 2)
    loose = LooseScene.of({"m": (seeds, LooseStyle(texture="random.png"), brush)})
    index = mi.UInt32(np.full(len(u), 4, dtype=np.uint32))  # the first image after the four built-ins
    inside = (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
    device = loose.colour(index, mi.Float(u.astype(np.float32)), mi.Float(v.astype(np.float32)), True)
    assert np.allclose(np.stack([c.numpy() for c in device], -1)[inside], colour[inside], atol=1e-5)


def test_an_image_of_a_brush_draws_as_that_brush(tmp_path):
    """A 16-bit grey PNG of the soft disc at 256² texel centres: its mini clouds equal the built-in's within the
    bilinear interpolation's error, and it reads as white."""
    n = 256
    t = (np.arange(n) + 0.5) / n
    u, v = np.meshgrid(t, t)
    built_in = Brush("soft_disc")
    Image.fromarray(np.round(built_in.alpha(u, v) * 65535).astype(np.uint16)).save(tmp_path / "disc.png")
    image = brush_of(LooseStyle(texture="disc.png"), tmp_path)
    assert not image.coloured and image.texels.shape == (n, n, 4)
    assert np.max(np.abs(mini_clouds(image) - mini_clouds(built_in))) < 2e-4


def quadrants(path, alpha: float = 1.0):
    """A 2 × 2 RGBA image: red, green / blue, white (rows top to bottom), all of ``alpha``."""
    texels = np.array([[[255, 0, 0], [0, 255, 0]], [[0, 0, 255], [255, 255, 255]]], dtype=np.uint8)
    rgba = np.concatenate([texels, np.full((2, 2, 1), round(alpha * 255), np.uint8)], -1)
    Image.fromarray(rgba, "RGBA").save(path)


@pytest.fixture(scope="module")
def coloured_splat(tmp_path_factory):
    """One camera-facing splat drawing the four quadrants, and its reference (64 spp × 2 seeds)."""
    from offline import ReferenceSettings, render_reference

    folder = tmp_path_factory.mktemp("coloured")
    quadrants(folder / "quadrants.png")
    scene, points, seed = one_splat(None, 0.3, 1.0, (48, 48), LooseStyle(texture="quadrants.png"), folder, lit=True)
    reference = render_reference(scene, ReferenceSettings(spp=64, seeds=2, mesh_factor=1.0), folder)
    return scene, points, reference


def test_a_coloured_texture_colours_the_realtime_and_the_reference_alike(coloured_splat):
    """The realtime albedo of a splat drawing the quadrants equals the reference's albedo AOV (its vertices'
    albedo times the texture, one-bounce pass) where both cover a pixel fully, but for the pixels its bilinear seams
    cross; the reference's radiance takes the same colours (the BSDF's base colour through the product texture)."""
    scene, points, reference = coloured_splat
    gb = splat(points, scene, EXACT, seed=0)
    ref = reference.aovs
    full = gb.coverage & (ref.coverage > 0.999)
    assert full.sum() > 300
    difference = np.abs(gb.albedo - ref.albedo).max(-1)[full]
    assert np.quantile(difference, 0.9) < 0.02
    albedo = ref.albedo[full]
    red = (albedo[:, 0] > 0.4) & (albedo[:, 1] < 0.1)
    blue = (albedo[:, 2] > 0.4) & (albedo[:, 0] < 0.1)
    assert red.sum() > 30 and blue.sum() > 30, "the quadrants' colours reach the reference"
    radiance = reference.radiance.mean[full]
    assert np.all(radiance[red, 0] > 2 * radiance[red, 1]) and np.all(radiance[blue, 2] > 2 * radiance[blue, 0])


def test_camera_facing_splats_of_a_rotated_instance_face_the_camera_on_both_sides():
    """A camera-facing square on an instance turned a quarter turn about y: the reference's square is built for that
    instance and faces the camera as the realtime's does, so both cover the same pixels (but for a pixel's width at
    the edges), where a square turned with the instance would be seen edge on."""
    from offline import ReferenceSettings, render_reference

    turn = (np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0)
    scene, points, _ = one_splat("square", 0.3, 1.0, (48, 48), instance=Instance(model="ball", rotation=turn))
    reference = render_reference(scene, ReferenceSettings(spp=16, seeds=2, mesh_factor=1.0), ".")
    covered = splat(points, scene, EXACT, seed=0).coverage
    truth = reference.aovs.coverage > 0.5
    assert truth.sum() > 200
    perimeter = 4 * np.sqrt(truth.sum())
    assert np.sum(covered != truth) < perimeter, (np.sum(covered != truth), perimeter)


def test_a_tune_trial_reads_its_problems_textures_from_the_scene_folder(tmp_path):
    """A tune's trial of a scene whose loose model draws a texture builds its points with the texture read from
    the problem's folder (the command's scene folder, not the working directory), where it was refused as not
    found before."""
    from comparisons.modelled import ModelledReference
    from tuning import objective
    from tuning.objective import Problem

    quadrants(tmp_path / "quadrants.png")
    scene, _, _ = one_splat(None, 0.3, 1.0, (24, 24), LooseStyle(texture="quadrants.png"), tmp_path, lit=True)
    grey = np.full((2, 24, 24, 3), 0.2)
    problem = Problem(scene, grey, grey * 1e-3, ModelledReference((), (), grey, grey * 1e-3), 2, 1, folder=tmp_path)
    assert np.isfinite(objective.evaluate(problem, FrameSettings())["relmse"])
    packed = objective.problem_points(problem).packed
    assert packed.loose.coloured

"""TAA (realtime.frame.taa): exact motion vectors, the history filter and clip, convergence of a static scene."""

from __future__ import annotations

import drjit as dr
import numpy as np
import pytest

from comparisons.disocclusion import trail_masks
from realtime import FrameSettings
from realtime.frame import taa
from realtime.lod import build_lods
from realtime.sampling import frame_jitter
from realtime.sequence import render_sequence
from realtime.splat import SplatScene, splat
from realtime.splat.view import View
from shared_scene import builtin
from shared_scene.backend import array_module
from shared_scene.camera import CameraFrame
from shared_scene.motion import instance_pose
from shared_scene.primitives import Cuboid, Ellipsoid
from shared_scene.scene import Camera, Instance, Model, Scene

_m = array_module()
Float, UInt32, Bool, Array3f = _m.Float, _m.UInt32, _m.Bool, _m.Array3f

BLOCK = Model(
    name="block",
    edits=(
        Ellipsoid(radii=(0.5, 0.35, 0.4), albedo=(0.7, 0.4, 0.2)),
        Cuboid(half_extents=(0.2,) * 3, translation=(0.3, 0.2, 0.1), blend=0.1),
    ),
    resolution=64,
)


@pytest.fixture(scope="module")
def block_points():
    return SplatScene.of({"block": build_lods(BLOCK)})


def _scene(camera: Camera, instances) -> Scene:
    return Scene(models=(BLOCK,), instances=instances, camera=camera)


def _geometry(points, scene: Scene, settings: FrameSettings, seed: int, frame: int):
    gb = splat(points, scene, settings, seed, frame)
    return gb, taa.Geometry.of_frame(gb, scene, settings, seed, frame, 0.0)


def _vector(a: np.ndarray):
    return Array3f(*(Float(np.ascontiguousarray(a[:, c], dtype=np.float32)) for c in range(3)))


def test_motion_vectors_reproject_the_previous_frame_within_a_hundredth_of_a_pixel(block_points):
    """Frame t − 1's world positions, moved to t by the instances' exact poses (float64), land at π_t(p) − m within
    0.01 px of the pixel sample they were drawn at, under camera motion and moving, turning, scaling instances; and
    an empty pixel's sky direction moves by the camera's turn alone."""
    cam0 = Camera(position=(0.5, 1.2, 4.0), target=(0.0, 0.2, 0.0), fov_y=40.0, resolution=(160, 96))
    cam1 = cam0.model_copy(update={"position": (0.8, 1.1, 3.7), "target": (0.1, 0.25, 0.0)})
    still = Instance(model="block", translation=(-0.7, 0.0, 0.0), rotation=(0.92388, 0.0, 0.38268, 0.0), scale=0.8)
    moving0 = Instance(model="block", translation=(0.7, 0.3, 0.0), scale=0.6)
    moving1 = Instance(model="block", translation=(0.78, 0.36, -0.05), rotation=(0.995, 0.0, 0.0998, 0.0), scale=0.64)
    before, now = _scene(cam0, (still, moving0)), _scene(cam1, (still, moving1))
    settings = FrameSettings()
    gb0, g0 = _geometry(block_points, before, settings, 3, 4)
    gb1, g1 = _geometry(block_points, now, settings, 3, 5)
    qy, qx = np.nonzero(gb0.coverage)
    p0, inst = gb0.position[qy, qx].astype(np.float64), gb0.instance[qy, qx]
    p1 = np.empty_like(p0)
    for i, (a, b) in enumerate(zip(before.instances, now.instances, strict=True)):
        pa, pb = instance_pose(a, 0.0), instance_pose(b, 0.0)
        sel = inst == i
        p1[sel] = pb.apply((p0[sel] - pa.translation) @ pa.rotation / pa.scale)
    mx, my, _, _ = taa.motion_vectors(_vector(p1), UInt32(inst), dr.full(Bool, True, len(inst)), g1, g0)
    x1, y1, _ = CameraFrame.of(cam1).project(p1)
    jx, jy = frame_jitter(3, 4)
    sample_x, sample_y = qx + 0.5 - jx, qy + 0.5 - jy
    x0, y0, _ = CameraFrame.of(cam0).project(p0)
    assert max(np.abs(x0 - sample_x).max(), np.abs(y0 - sample_y).max()) < 0.01  # the gbuffer's own positions
    assert np.abs(x1 - mx.numpy() - sample_x).max() < 0.01
    assert np.abs(y1 - my.numpy() - sample_y).max() < 0.01
    assert np.abs(mx.numpy()).max() > 5.0  # the motion is not small

    ey, ex = np.nonzero(~gb1.coverage)
    origin, d = CameraFrame.of(cam1).pinhole_ray(ex + 0.5, ey + 0.5)
    mx, my, _, _ = taa.motion_vectors(_vector(d), UInt32(0), dr.full(Bool, False, len(ex)), g1, g0, _vector(d))
    far_x, far_y, _ = CameraFrame.of(cam0).project(cam0.position + 1e7 * d)
    assert np.abs(ex + 0.5 - mx.numpy() - far_x).max() < 0.01
    assert np.abs(ey + 0.5 - my.numpy() - far_y).max() < 0.01


def test_catmull_rom_reads_texel_centres_exactly_and_keeps_constants():
    size = (7, 5)
    rng = np.random.default_rng(1)
    image = rng.random((5, 7, 3)).astype(np.float32)
    flat = taa.pack(_vector(image.reshape(-1, 3)))
    y, x = np.mgrid[0:5, 0:7]
    at_centres = taa.sample_history(flat, Float(x.ravel() + 0.5), Float(y.ravel() + 0.5), size, "catmull_rom")
    assert np.allclose(np.stack([c.numpy() for c in at_centres], -1), image.reshape(-1, 3), atol=1e-6)
    u = rng.random((200, 2)) * np.array([7, 5])
    constant = taa.pack(_vector(np.full((35, 3), 0.37)))
    for kind in ("catmull_rom", "bilinear"):
        out = taa.sample_history(constant, Float(u[:, 0]), Float(u[:, 1]), size, kind)
        assert np.allclose(out.x.numpy(), 0.37, atol=1e-6)


def test_ycocg_round_trips_and_the_clip_lands_in_the_box():
    rng = np.random.default_rng(2)
    c = _vector(rng.random((100, 3)))
    back = taa.from_ycocg(taa.to_ycocg(c))
    assert np.allclose(np.stack([v.numpy() for v in back], -1), np.stack([v.numpy() for v in c], -1), atol=1e-6)
    h = _vector(rng.normal(0.0, 2.0, (100, 3)))
    centre, extent = _vector(rng.normal(0.0, 0.5, (100, 3))), _vector(rng.random((100, 3)) + 0.1)
    out = taa.clip_towards(h, centre, extent)
    o, cc, e, hh = (np.stack([v.numpy() for v in a], -1) for a in (out, centre, extent, h))
    assert np.all(np.abs(o - cc) <= e * (1 + 1e-5))
    inside = np.all(np.abs(hh - cc) <= e, axis=1)
    assert np.allclose(o[inside], hh[inside])
    direction = np.cross(o - cc, hh - cc)  # the clip moves along the line to the centre
    assert np.allclose(direction, 0.0, atol=1e-4)


@pytest.fixture(scope="module")
def static_runs():
    """32 frames × 4 runs of the static built-in scene, without TAA (the frames alone) and in the geometric mode."""
    scene = builtin.get("tiny").scaled(0.2)
    out = {}
    for mode in ("off", "geometric"):
        frames = list(render_sequence(scene, FrameSettings(taa=mode), frames=32, runs=4))
        out[mode] = np.array([[f.resolved[k]["radiance"] for f in frames] for k in range(4)])  # K, F, H, W, 3
    return out


def test_static_scene_converges_below_a_quarter_of_one_frames_noise(static_runs):
    """With the geometric mode, the spread over runs after 32 frames is below ¼ of one frame's (measured 0.21 at
    160×90), and the accumulated mean stays on the frames' own mean: bias² below 5 % of one frame's noise."""
    raw, runs = static_runs["off"], static_runs["geometric"]
    k, f = raw.shape[:2]
    one = raw[:, 0].var(axis=0, ddof=1).mean()
    last = runs[:, -1].var(axis=0, ddof=1)
    assert np.sqrt(last.mean() / one) < 0.25
    pooled = raw.reshape(k * f, *raw.shape[2:])
    bias2 = (runs[:, -1].mean(0) - pooled.mean(0)) ** 2 - last / k - pooled.var(axis=0, ddof=1) / (k * f)
    assert bias2.mean() < 0.05 * one
    assert abs(runs[:, -1].mean() / pooled.mean() - 1.0) < 0.01


def test_geometric_validation_ghosts_less_than_the_colour_clamp():
    """Moving instances uncover the stage (``seq_disocclusion``, 160×90, 16 frames × 4 runs): in the disoccluded
    trails (:mod:`comparisons.disocclusion`), the geometric mode's error against the frames' own expectation (the
    mean of the runs' un-accumulated frames) is below the colour clamp's, and so is its ghost (the error's part
    common to the runs). Measured 0.0124 against 0.0249 (MSE) over 24 frames; asserted with a 20 % margin."""
    scene = builtin.get("seq_disocclusion")
    scene = scene.scaled(160 / scene.camera.resolution[0])
    error, ghost = {}, {}
    for mode in ("clamp", "geometric"):
        frames = list(render_sequence(scene, FrameSettings(taa=mode), frames=16, runs=4))
        out = np.array([[f.resolved[k]["radiance"] for f in frames] for k in range(4)])
        raw = np.array([[f.raw[k]["radiance"] for f in frames] for k in range(4)])
        mask = trail_masks(np.array([f.gbuffers[0].instance for f in frames]), np.array([f.motion[0] for f in frames]))
        assert mask[1:].sum() > 500  # the sequence does uncover something
        expected = raw.mean(0)
        error[mode] = ((out - expected) ** 2).mean(-1)[:, mask].mean()
        common = ((out.mean(0) - expected) ** 2).mean(-1) - out.var(0, ddof=1).mean(-1) / 4
        ghost[mode] = common[mask].mean()
    assert error["geometric"] < 0.8 * error["clamp"]
    assert ghost["geometric"] < 0.8 * ghost["clamp"]


def test_the_trail_mask_follows_an_uncovered_region_and_ignores_jittered_silhouettes():
    """A square moving 3 px per frame right over a static background: the strip it uncovers is disoccluded, stays
    in the mask ``window`` frames, then leaves it; a silhouette moving by less than a pixel and a splat hole (an
    empty pixel amid the surface) are never counted."""
    h, w, frames = 20, 40, 12
    ids = np.zeros((frames, h, w), dtype=np.uint32)
    motion = np.zeros((frames, h, w, 2), dtype=np.float32)
    for t in range(frames):
        ids[t, 5:15, 3 * t : 3 * t + 8] = 1
        motion[t, 5:15, 3 * t : 3 * t + 8, 0] = 3.0
    masks = trail_masks(ids, motion, window=4)
    assert masks[1, 6:14, 0:3].all() and not masks[1, 6:14, 3:].any()  # the strip uncovered, not the square
    assert masks[4, 6:14, 0:3].all() and not masks[5, 6:14, 0:3].any()  # four frames on, then gone
    assert not masks[:, :4].any() and not masks[:, 16:].any()  # beyond a pixel's slack of the square's rows
    wobble = np.zeros((frames, h, w), dtype=np.uint32)
    for t in range(frames):
        wobble[t, 5:15, 10 : 18 + t % 2] = 1
    wobble[6, 9, 13] = 0xFFFFFFFF  # a hole in frame 6
    assert not trail_masks(wobble, np.zeros_like(motion)).any()


def _uniform_frame(w: int = 8, h: int = 6):
    """A Geometry of an empty w × h frame, and a Reprojection reading every pixel's history at its own centre."""
    scene = _scene(Camera(resolution=(w, h)), (Instance(model="block"),))
    view = View.of(scene, FrameSettings(), 0, 0)
    n = w * h
    empty = taa.Geometry(view, np.zeros((1, 3, 4)), dr.full(_m.UInt64, taa.EMPTY_SURFACE, n))
    pixel = np.arange(n)
    x, y = Float(pixel % w + 0.5), Float(pixel // w + 0.5)
    return empty, taa.Reprojection(x, y, dr.full(Bool, True, n), Float(0.0), Float(0.0))


def _ycocg(c: np.ndarray) -> np.ndarray:
    r, g, b = c[:, 0], c[:, 1], c[:, 2]
    return np.stack([r / 4 + g / 2 + b / 4, r / 2 - b / 2, -r / 4 + g / 2 - b / 4], -1)


@pytest.mark.parametrize("option", ["luma_weight", "anti_flicker"])
def test_the_blend_options_are_their_closed_forms(option):
    """With the clip box wide open (variance clip, γ = 10⁶), Karis's luma weighting and Playdead's anti-flicker
    feedback give their formulas, computed here in NumPy from the same current and history colours."""
    rng = np.random.default_rng(3)
    now, reprojection = _uniform_frame()
    current, history = rng.random((48, 3)) * 2.0, rng.random((48, 3)) * 2.0
    settings = FrameSettings(taa="variance", taa_gamma=1e6, **{f"taa_{option}": True})
    out = taa.resolve_layer(
        taa.pack(_vector(current)), taa.History(taa.pack(_vector(history))), reprojection, now, settings
    )
    got = out.colour.numpy().reshape(-1, 4)[:, :3]
    yc, yh = _ycocg(current), _ycocg(history)
    if option == "luma_weight":
        a = settings.taa_alpha
        wc, wh = a / (1 + yc[:, :1]), (1 - a) / (1 + yh[:, :1])
        y = (wc * yc + wh * yh) / (wc + wh)
    else:
        difference = np.abs(yc[:, 0] - yh[:, 0]) / np.maximum(np.maximum(yc[:, 0], yh[:, 0]), 0.2)
        keep = (
            settings.taa_feedback_min + (settings.taa_feedback_max - settings.taa_feedback_min) * (1 - difference) ** 2
        )
        y = keep[:, None] * yh + (1 - keep[:, None]) * yc
    rgb = np.stack([y[:, 0] + y[:, 1] - y[:, 2], y[:, 0] + y[:, 2], y[:, 0] - y[:, 1] - y[:, 2]], -1)
    assert np.allclose(got, np.maximum(rgb, 0.0), atol=1e-5)


def test_layers_accumulated_apart_compose_the_radiance_and_converge():
    """With ``taa_layers``, the direct light, the sky's light, the fog and the AO keep histories of their own: the
    radiance composed of them stays on the frames' own mean (within 1 %), and both it and the AO converge over 16
    frames below ¼ of one frame's variance."""
    scene = builtin.get("tiny").scaled(0.2)
    frames = list(render_sequence(scene, FrameSettings(taa_layers=True), frames=16, runs=3))
    last = frames[-1].resolved[0]
    assert {"radiance", "direct.environment", "AO"} <= set(last)
    direct = frames[-1].raw[0]["radiance"] - frames[-1].raw[0]["direct.environment"]
    assert np.abs(direct).max() > 0  # the frame has direct light besides the sky's
    raw = np.mean([f.raw[k]["radiance"] for f in frames for k in range(3)])
    assert abs(np.mean([frames[-1].resolved[k]["radiance"] for k in range(3)]) / raw - 1.0) < 0.01
    for name in ("radiance", "AO"):
        first = np.var([f.raw[k][name] for f in frames[:1] for k in range(3)], axis=0, ddof=1).mean()
        final = np.var([frames[-1].resolved[k][name] for k in range(3)], axis=0, ddof=1).mean()
        assert final < 0.25 * first, name

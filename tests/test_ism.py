"""Imperfect shadow maps: the dual paraboloid's projection, the pull-push, and the sparse per-map sample subsets."""

from __future__ import annotations

import drjit as dr
import numpy as np
import pytest
from test_shading import ball_scene

from realtime import FrameSettings, build_points
from realtime.frame.ism import ism_atlas, paraboloid_views, pull_push
from realtime.frame.shadow_map import MapView, locate, view_table
from realtime.splat import SplatScene
from shared_scene.backend import array_module
from shared_scene.field import device_points
from shared_scene.lights import Point, Spot

_m = array_module()


def test_the_paraboloid_maps_its_hemisphere_onto_the_unit_disc_as_the_closed_form():
    """Directions w of the hemisphere around the map's axis f land at (w·r, w·u) / (1 + w·f) (Brabec et al.),
    inside the unit disc, the rim at w·f = 0; the inverse (2x, 2y, 1 − x² − y²) / (1 + x² + y²) gives w back; the
    depth is the distance; and the device projection (locate) agrees with the NumPy one."""
    rng = np.random.default_rng(0)
    view = MapView.paraboloid((0.3, -0.2, 0.5), (0.2, 1.0, -0.1), (1.0, 0.0, 0.0), 64)
    w = rng.normal(size=(5000, 3))
    w /= np.linalg.norm(w, axis=-1, keepdims=True)
    w[:, :] = np.where((w @ view.forward)[:, None] < 0, w - 2 * (w @ view.forward)[:, None] * view.forward, w)
    dist = rng.uniform(0.1, 5.0, len(w))
    p = view.origin + dist[:, None] * w
    x, y, depth = view.project(p)
    sx, sy = 2 * x / 64 - 1, 1 - 2 * y / 64
    assert np.all(sx**2 + sy**2 <= 1 + 1e-9)
    np.testing.assert_allclose(np.c_[sx, sy], np.c_[w @ view.right, w @ view.up] / (1 + w @ view.forward)[:, None],
                               atol=1e-12)  # fmt: skip
    back = np.c_[2 * sx, 2 * sy, 1 - sx**2 - sy**2] / (1 + sx**2 + sy**2)[:, None]
    np.testing.assert_allclose(back @ np.array([view.right, view.up, view.forward]), w, atol=1e-12)
    np.testing.assert_allclose(depth, dist, rtol=1e-12)
    table = {
        key: dr.gather(type(value), value, dr.zeros(_m.UInt32, len(p))) for key, value in view_table([view]).items()
    }
    gx, gy, gdepth, _, front = locate(table, 64, device_points(p))
    np.testing.assert_allclose(np.c_[gx.numpy(), gy.numpy(), gdepth.numpy()], np.c_[x, y, depth], rtol=2e-5, atol=2e-4)
    assert front.numpy().all()
    lo, hi = paraboloid_views(Point(position=(0, 0, 0)), 64)
    np.testing.assert_allclose(lo.forward, -hi.forward)  # the two halves cover the sphere


def test_pull_push_fills_holes_and_hidden_samples_inside_a_surface_but_not_beside_it():
    """A square surface at depth 2 sampled at 60 % in front of a wall at depth 5 sampled fully around it, and an
    empty region beside both: the square's holes take ~2 and its wall samples that show through are replaced; the
    wall outside the square keeps its depth; the empty region stays empty; a fully sampled map is unchanged."""
    r = 32
    rng = np.random.default_rng(1)
    wall = np.full((r, r), 5.0, np.float32)
    wall[:, 24:] = np.inf  # nothing there
    square = np.zeros((r, r), bool)
    square[8:20, 6:18] = True
    sampled = rng.random((r, r)) < 0.6
    depth = wall.copy()
    depth[square] = np.where(sampled[square], 2.0, np.where(rng.random(square.sum()) < 0.5, 5.0, np.inf))
    angles = _m.Float([2.0 / r])
    out = pull_push(_m.Float(depth.ravel()), angles, r, 3).numpy().reshape(r, r)
    inner = np.zeros_like(square)
    inner[10:18, 8:16] = True  # the square less a border the pyramid's blocks straddle
    np.testing.assert_allclose(out[inner], 2.0, rtol=1e-6)
    outside = ~square
    outside[6:22, 4:20] = False
    assert np.all(out[outside & (wall < np.inf)] == 5.0)
    assert np.all(np.isinf(out[:, 26:]))
    full = np.full((r, r), 3.0, np.float32)
    assert np.array_equal(pull_push(_m.Float(full.ravel()), angles, r, 3).numpy(), full.ravel())


@pytest.fixture(scope="module")
def ism_scene():
    scene = ball_scene(Spot(position=(1.0, 1.6, 0.5), direction=(-1.0, -1.6, -0.5), outer_angle=40))
    scene = scene.model_copy(update={"lights": (*scene.lights, Point(position=(0.35, 0.9, 0.25)))})
    return scene, SplatScene.of(build_points(scene))


def test_each_map_and_frame_draws_its_own_sparse_subset(ism_scene):
    """With few samples per map and no hole filling, each map is covered by at most ism_points texels; two frames
    (or seeds) draw different subsets, and one seed and frame give the same bits."""
    scene, points = ism_scene
    settings = FrameSettings(ism_points=2000, ism_holes="enlarge", ism_resolution=64)
    sparse = settings.replace(ism_holes="pull_push", ism_levels=0)

    def depths(s, seed, frame):
        return [m.depth for maps in ism_atlas(points, scene, s, seed, frame).values() for m in maps]

    first = depths(sparse, 0, 0)
    assert len(first) == 3  # a spot's map and a point light's two halves
    assert all(np.isfinite(d).sum() <= 2000 for d in first)
    assert np.isfinite(first[0]).sum() > 200 and np.isfinite(first[2]).sum() > 200
    for a, b in zip(first, depths(sparse, 0, 0), strict=True):
        assert np.array_equal(a, b)
    assert not np.array_equal(first[0], depths(sparse, 0, 1)[0])
    assert not np.array_equal(first[0], depths(sparse, 1, 0)[0])
    enlarged = depths(settings, 0, 0)
    assert np.isfinite(enlarged[0]).sum() > 2 * np.isfinite(first[0]).sum()  # splats grown to a sample's share
    dr.sync_thread()

"""The hierarchical evaluator: culled evaluation equals brute force, and no surface voxel is ever missed."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from strategies import models

from shared_scene import builtin
from shared_scene.backend import array_module
from shared_scene.field import EDIT_BITS, EditTable, evaluate, evaluate_points
from shared_scene.field.evaluator import APRON_ROWS
from shared_scene.field.sparse import BLOCK, pack_material, sample_coordinates, sample_index, unpack_material
from shared_scene.primitives import Ellipsoid, Stroke
from shared_scene.scene import Model

_m = array_module()
Array3u, Array3f, UInt32, Float = _m.Array3u, _m.Array3f, _m.UInt32, _m.Float


def stored_samples(field):
    nodes = field.sample_nodes()
    return nodes, positions(field, nodes)


def positions(field, nodes: np.ndarray) -> np.ndarray:
    """Node positions by the evaluator's own formula, so both sides sample the very same float32 points."""
    p = field.node_position(Array3u(*(UInt32(np.ascontiguousarray(nodes[:, i], dtype=np.uint32)) for i in range(3))))
    return np.stack([c.numpy() for c in p], -1)


def brute(model, points):
    return evaluate_points(EditTable.of(model.edits), points)


def assert_matches_brute_force(model, resolution):
    field, stats = evaluate(model, resolution)
    if stats.BlockCount == 0:  # nothing stored is right only where the field has no surface at all
        assert not dense_sign_changes(model, field)
        return field, stats
    _, points = stored_samples(field)
    d, albedo, rough = brute(model, points)
    np.testing.assert_allclose(field.distance.numpy(), d, atol=1e-5 * field.voxel_size, rtol=1e-5)
    expected = pack_material(Array3f(*(Float(albedo[:, c].copy()) for c in range(3))), Float(rough)).numpy()
    got = field.material.numpy()
    per_byte = np.abs(np.stack([(got >> s & 0xFF).astype(int) - (expected >> s & 0xFF) for s in (0, 8, 16, 24)]))
    assert per_byte.max() <= 1, "material differs by more than one 8-bit step"
    assert np.mean(got == expected) > 0.999, "materials should agree exactly but for rounding ties"
    return field, stats


CARVED_AWAY = Model(  # found by hypothesis: an add, then a larger subtract, leaves no surface and no block
    name="carved", edits=(Ellipsoid(radii=(0.25,) * 3), Ellipsoid(radii=(0.5,) * 3, op="subtract")), resolution=32
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(models())
@example(model=CARVED_AWAY)
def test_culled_samples_equal_brute_force(model):
    """Every stored sample (distance, albedo, roughness) equals the whole edit list folded there."""
    assert_matches_brute_force(model, 32)


def sign_change_voxels(distance: np.ndarray) -> set[tuple[int, int, int]]:
    """Dual voxels (lower-corner node (i, j, k)) whose 8 corner samples are not all of one sign."""
    neg = distance < 0
    corners = [
        neg[i : neg.shape[0] - 1 + i, j : neg.shape[1] - 1 + j, k : neg.shape[2] - 1 + k]
        for i in (0, 1)
        for j in (0, 1)
        for k in (0, 1)
    ]
    any_neg = np.logical_or.reduce(corners)
    all_neg = np.logical_and.reduce(corners)
    return set(map(tuple, np.argwhere(any_neg & ~all_neg)))


def dense_sign_changes(model, field):
    dims = field.dims
    nodes = np.stack(np.meshgrid(*[np.arange(n) for n in dims], indexing="ij"), -1).reshape(-1, 3)
    d, _, _ = brute(model, positions(field, nodes))
    return sign_change_voxels(d.reshape(dims))


def sparse_sign_changes(field):
    d = field.block_samples(field.distance.numpy())  # [block, z, y, x]
    found = set()
    blocks = np.stack([c.numpy() for c in field.block], -1).astype(np.int64) * BLOCK
    for b, grid in zip(blocks, d, strict=True):
        for v in sign_change_voxels(np.transpose(grid, (2, 1, 0))):
            found.add((b[0] + v[0], b[1] + v[1], b[2] + v[2]))
    return found


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(models(max_edits=8))
def test_no_surface_voxel_is_missed(model):
    """The sign-change voxels of the sparse blocks are exactly those of a dense brute-force grid over the whole
    of the model's bounds: no holes (and no blocks at all for a model carved away whole)."""
    field, _ = evaluate(model, 24)
    assume(np.prod(field.dims) < 2e6)  # soft blends on slender bound primitives can make the bounds very loose
    assert sparse_sign_changes(field) == dense_sign_changes(model, field)


def test_a_model_carved_away_whole_has_no_blocks():
    field, stats = evaluate(CARVED_AWAY)
    assert field.block_count == 0 and stats.BlockCount == 0 and stats.VoxelCount == 0


def test_builtin_tiny_matches_brute_force_and_culls():
    model = builtin.get("tiny").models[0]
    field, stats = assert_matches_brute_force(model, 64)
    assert stats.BlockEvalCount < stats.ElementCount * stats.BlockCount
    assert dense_sign_changes(model, field) == sparse_sign_changes(field)


def test_far_soft_blend_edit_is_dropped_but_a_reaching_one_is_kept():
    """An add far outside its blend radius of the surface is culled from nearby blocks; one that reaches
    the surface only through the blend of the edit after it is kept there."""
    far = Ellipsoid(radii=(0.05,) * 3, translation=(0.9, 0, 0), blend=0.05)
    near = Ellipsoid(radii=(0.05,) * 3, translation=(0.0, 0.62, 0), blend=0.3)
    body = Ellipsoid(radii=(0.5,) * 3, blend=0.3)
    model = Model(name="m", edits=(far, near, body), resolution=48)
    field, stats = assert_matches_brute_force(model, 48)
    index = field.edit_index.numpy() & ((1 << EDIT_BITS) - 1)
    begin, end = field.edit_begin.numpy(), field.edit_end.numpy()
    centres = field.origin + (np.stack([c.numpy() for c in field.block], -1) * BLOCK + 2) * field.voxel_size
    lists = [set(index[b:e]) for b, e in zip(begin, end, strict=True)]
    near_body_top = [s for s, c in zip(lists, centres, strict=True) if abs(c[0]) < 0.1 and c[1] > 0.45]
    assert near_body_top and all(1 in s for s in near_body_top)
    far_from_sphere0 = [s for s, c in zip(lists, centres, strict=True) if c[0] < -0.2]
    assert far_from_sphere0 and not any(0 in s for s in far_from_sphere0)


@pytest.mark.parametrize("resolution", [16, 40])
def test_stats_are_consistent(resolution):
    model = builtin.get("tiny").models[0]
    field, stats = evaluate(model, resolution)
    assert stats.BlockCount == field.block_count == len(field.edit_begin.numpy())
    assert stats.BlockEvalCount == int((field.edit_end.numpy() - field.edit_begin.numpy()).sum())
    assert 0.0 <= stats.CullingEfficiency < 1.0
    assert stats.TimePerPrimPerBlock == pytest.approx(stats.EvaluatorTime / stats.BlockEvalCount)
    assert 0 < stats.VoxelCount <= 64 * stats.BlockCount
    blocks = {tuple(b) for b in np.stack([c.numpy() for c in field.block], -1).tolist()}
    owned = sum(tuple(np.add(b, o)) in blocks for b in blocks for o in APRON_ROWS[:, 2].tolist())
    assert stats.ApronRowFolds == len(APRON_ROWS) * stats.BlockCount - owned > 0  # the rest are copied
    assert owned > 0


def test_sample_layout_round_trips():
    """sample_index and sample_coordinates are inverse, and sample_nodes follows the same layout."""
    n_blocks = 3
    index = np.arange(n_blocks * 125)
    x, b, y, z = sample_coordinates(index, n_blocks)
    assert np.array_equal(sample_index(b, x, y, z, n_blocks), index)
    assert set(map(tuple, np.stack([x, y, z], -1))) == {(i, j, k) for i in range(5) for j in range(5) for k in range(5)}


def test_material_packing_round_trips_within_one_step():
    rng = np.random.default_rng(3)
    albedo, rough = rng.uniform(0, 1, (1000, 3)), rng.uniform(0, 1, 1000)
    packed = pack_material(Array3f(*(Float(albedo[:, c]) for c in range(3))), Float(rough))
    a2, r2 = unpack_material(packed)
    srgb = lambda v: np.where(v <= 0.0031308, 12.92 * v, 1.055 * v ** (1 / 2.4) - 0.055)  # noqa: E731
    back = np.stack([c.numpy() for c in a2], -1)
    assert np.abs(srgb(back) - srgb(albedo)).max() <= 0.5 / 255 + 1e-6
    assert np.abs(r2.numpy() - rough).max() <= 0.5 / 255 + 1e-6


def test_stroke_chords_are_narrowed_without_changing_the_field():
    """Blocks keep only the chords of a stroke that can be its minimum there, and the field stays exact."""
    stroke = Stroke(
        points=((-0.6, 0, 0), (-0.2, 0.5, 0.1), (0.2, -0.5, -0.1), (0.6, 0, 0)), radii=(0.08, 0.03), blend=0.02
    )
    model = Model(name="m", edits=(Ellipsoid(radii=(0.2, 0.2, 0.2), translation=(0, -0.3, 0)), stroke), resolution=128)
    field, _ = assert_matches_brute_force(model, 128)
    refs = field.edit_index.numpy()
    ids, first, last = refs & ((1 << EDIT_BITS) - 1), (refs >> EDIT_BITS) & 31, refs >> (EDIT_BITS + 5)
    spans = (last - first)[ids == 1]
    assert spans.size and spans.min() >= 1 and spans.max() <= 16
    assert np.median(spans) <= 4, "most blocks should need only a few of the 16 chords"

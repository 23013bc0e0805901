"""Re-evaluation after an edit (shared_scene.field.incremental): array for array the field, its lists and its
descent's levels that evaluating the changed model from scratch gives, recomputing only the leaves where a changed
edit is named by the previous or the new culled lists."""

from __future__ import annotations

import numpy as np
import pytest

from shared_scene import builtin
from shared_scene.field import EDIT_BITS, evaluate
from shared_scene.field.incremental import changed_edits, descent_order, reevaluate
from shared_scene.primitives import Cuboid, Ellipsoid, Stroke
from shared_scene.scene import Model

BASE = (  # a slab and a post that hold the bounds, with room for the others to move and blend
    Cuboid(half_extents=(0.4, 0.1, 0.4), translation=(0.0, -0.15, 0.0), albedo=(0.6, 0.6, 0.6)),
    Cuboid(half_extents=(0.02, 0.25, 0.02), translation=(0.38, 0.1, 0.38), albedo=(0.6, 0.6, 0.6)),
    Ellipsoid(radii=(0.12, 0.1, 0.12), translation=(-0.15, 0.0, 0.05), blend=0.04, albedo=(0.7, 0.2, 0.1)),
    Stroke(
        points=((0.0, 0.0, -0.2), (0.1, 0.15, -0.1), (0.2, 0.1, 0.0), (0.25, 0.0, 0.15)),
        radii=(0.03, 0.05),
        blend=0.03,
        albedo=(0.1, 0.3, 0.7),
    ),
    Ellipsoid(radii=(0.06,) * 3, translation=(0.1, -0.05, 0.1), op="subtract", blend=0.01),
    Ellipsoid(radii=(0.08,) * 3, translation=(-0.2, -0.05, -0.15), op="paint", blend=0.02, albedo=(0.1, 0.8, 0.1)),
    Ellipsoid(radii=(0.07,) * 3, translation=(0.18, -0.02, -0.18), blend=0.01, albedo=(0.9, 0.9, 0.2)),
)
RESOLUTION = 48


def _model(edits) -> Model:
    return Model(name="parts", edits=tuple(edits), voxel_size=0.8 / RESOLUTION)


def _moved(index: int, **changes) -> Model:
    edits = list(BASE)
    edits[index] = type(BASE[index]).model_validate({**dict(BASE[index]), **changes})
    return _model(edits)


def _arrays(field) -> list[np.ndarray]:
    out = [np.stack([c.numpy() for c in field.block], -1)]
    out += [a.numpy() for a in (field.distance, field.material, field.edit_begin, field.edit_end, field.edit_index)]
    for level in field.levels:
        out += [np.stack([c.numpy() for c in level.cells], -1).reshape(-1, 3)]
        out += [a.numpy() for a in (level.begin, level.end, level.index)]
    return out


def _naming(field, edits: np.ndarray) -> set[tuple]:
    """Leaf blocks whose culled list names one of ``edits``."""
    index = field.edit_index.numpy() & ((1 << EDIT_BITS) - 1)
    blocks = np.stack([c.numpy() for c in field.block], -1)
    begin, end = field.edit_begin.numpy(), field.edit_end.numpy()
    return {tuple(b) for b, i, j in zip(blocks, begin, end, strict=True) if np.isin(index[i:j], edits).any()}


def _check(before: Model, after: Model, resolution=None):
    """The re-evaluation equals the from-scratch field on the same grid array for array; the leaves it recomputed
    are among those whose previous or new list names a changed edit (the lists of two from-scratch evaluations),
    and it copied the rest. Returns (recomputed, blocks)."""
    previous, _ = evaluate(before, resolution, keep_levels=True)
    field, stats = reevaluate(previous, before, after, resolution)
    assert previous.grid.holds(*after.bounds())
    scratch, scratch_stats = evaluate(after, keep_levels=True, grid=previous.grid)
    got, expected = _arrays(field), _arrays(scratch)
    assert len(got) == len(expected)
    for a, b in zip(got, expected, strict=True):
        assert a.shape == b.shape and np.array_equal(a, b)
    assert (stats.BlockCount, stats.BlockEvalCount, stats.VoxelCount) == (
        scratch_stats.BlockCount,
        scratch_stats.BlockEvalCount,
        scratch_stats.VoxelCount,
    )
    changed = changed_edits(before, after)
    region = _naming(previous, changed) | _naming(scratch, changed)
    recomputed = stats.BlockCount - stats.ReusedBlocks
    copied = {tuple(b) for b in _arrays(field)[0]} - region
    assert recomputed <= len(region) and len(copied) >= stats.BlockCount - len(region)
    return recomputed, stats.BlockCount


def test_a_moving_subtract_recomputes_only_where_it_carves():
    recomputed, blocks = _check(_model(BASE), _moved(4, translation=(0.12, -0.05, 0.08)))
    assert 0 < recomputed < blocks / 3


def test_a_moving_paint_recomputes_only_its_reach():
    recomputed, blocks = _check(_model(BASE), _moved(5, translation=(-0.18, -0.05, -0.12)))
    assert 0 < recomputed < blocks / 3


def test_a_blend_radius_that_bridges_to_untouched_edits():
    """The last add's blend grows from 0.01 to 0.06: it now melts into the slab it met at a crease, and everything
    it reaches is recomputed (the identity with the from-scratch field checks it)."""
    recomputed, blocks = _check(_model(BASE), _moved(6, blend=0.06))
    assert 0 < recomputed < blocks / 3


def test_an_edit_moved_across_a_block_boundary():
    """The ellipsoid moves by one block and a half (6 voxels) along x."""
    h = 0.8 / RESOLUTION
    recomputed, blocks = _check(_model(BASE), _moved(2, translation=(-0.15 + 6 * h, 0.0, 0.05)))
    assert 0 < recomputed < blocks / 2


def test_a_stroke_that_bends():
    points = ((0.0, 0.0, -0.2), (0.1, 0.2, -0.1), (0.2, 0.1, 0.0), (0.25, 0.0, 0.15))
    recomputed, blocks = _check(_model(BASE), _moved(3, points=points))
    assert 0 < recomputed < blocks / 3


def test_nothing_changed_copies_everything_and_a_model_that_outgrows_its_grid_starts_again():
    previous, _ = evaluate(_model(BASE), keep_levels=True)
    _, same = reevaluate(previous, _model(BASE), _model(BASE))
    assert same.ReusedBlocks == same.BlockCount > 0
    grown = _moved(6, translation=(0.7, -0.02, -0.18))
    assert not previous.grid.holds(*grown.bounds())
    field, stats = reevaluate(previous, _model(BASE), grown)
    scratch, _ = evaluate(grown, keep_levels=True)
    assert stats.ReusedBlocks == 0 and field.grid == scratch.grid != previous.grid
    assert all(np.array_equal(a, b) for a, b in zip(_arrays(field), _arrays(scratch), strict=True))


@pytest.fixture(scope="module")
def lion_frames():
    scene = builtin.get("seq_lion_mouth")
    return scene.at(0.3).models[0], scene.at(0.35).models[0]


@pytest.mark.parametrize("resolution", [24, 48])
def test_the_lions_jaw(lion_frames, resolution):
    """Between two frames of seq_lion_mouth (47 of 1,000 edits turn about the hinge)."""
    recomputed, blocks = _check(*lion_frames, resolution)
    assert 0 < recomputed < blocks


def test_descent_order_is_the_evaluators():
    """The order :func:`descent_order` gives a level's cells is the order the evaluator writes them in."""
    field, _ = evaluate(builtin.get("seq_lion_mouth").models[0], 24, keep_levels=True)
    for level in field.levels:
        cells = np.stack([c.numpy() for c in level.cells], -1).reshape(-1, 3)
        np.testing.assert_array_equal(
            descent_order(cells[::-1], level.size, field.grid.root), np.arange(len(cells))[::-1]
        )

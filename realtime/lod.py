"""Levels of detail: an independent point cloud per level, each from its own evaluation of the model.

Level l samples the model at ``resolution / 2^l`` voxels along its longest side (the field is re-evaluated, not
decimated), for as long as that stays ≥ :data:`MIN_RESOLUTION`, and at most :data:`MAX_LEVELS` levels. A level
that keeps fewer than 1/8 of the previous level's points (a quarter is expected: points cover a surface) has lost
features thinner than its voxel, and it and every coarser level are dropped: the splatter then draws the last good
level, with more points than it needs, rather than nothing.

A model whose edits change (an animated one, from frame to frame) is built again from its previous build
(``previous``): each level's field is re-evaluated where the changed edits reach
(:func:`shared_scene.field.incremental.reevaluate`, equal to evaluating it anew) and its points built from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from shared_scene.field import EditTable, evaluate
from shared_scene.field.incremental import reevaluate
from shared_scene.field.sparse import EvalStats, SparseField
from shared_scene.scene import Model
from shared_scene.splat_brush import Brush, brush_of
from shared_scene.splat_seeds import Seeds, seeds_of
from shared_scene.splat_style import LooseStyle

from .bricks.atlas import BrickLevel, build_bricks
from .points import PointCloud, build

MIN_RESOLUTION = 16
MAX_LEVELS = 6
LOST_SURFACE = 8  # a level with fewer than 1/8 of the previous level's points has lost part of the surface


@dataclass(frozen=True)
class ModelPoints:
    name: str
    resolutions: tuple[int, ...]  # level 0 first
    levels: tuple[PointCloud, ...]
    stats: tuple[EvalStats, ...]  # the evaluator's, with ClusterCount and BrickCount filled in
    # Kept for a rebuild after an edit (build_lods' ``keep``): the model built, its edit table and each level's
    # field with its descent's levels; None otherwise.
    source: tuple[Model, EditTable, tuple[SparseField, ...]] | None = None
    bricks: tuple[BrickLevel, ...] | None = None  # each level's bricks (build_lods' ``bricks``), for realtime.bricks
    seeds: Seeds | None = None  # a loose model's seeds (shared_scene.splat_seeds), from its level-0 field
    style: LooseStyle | None = None  # the model's splat style: None tight
    brush: Brush | None = None  # a loose model's brush (shared_scene.splat_brush)

    @property
    def point_count(self) -> int:
        return sum(c.point_count for c in self.levels)


def level_resolutions(model: Model, resolution: int | None = None, levels: int | None = None) -> list[int]:
    """``resolution`` (default: the model's own sampling) halved per level (module docstring)."""
    if resolution is None:
        resolution = round(model.sampled_resolution())
    out = [int(resolution)]
    while len(out) < (levels or MAX_LEVELS) and out[-1] // 2 >= MIN_RESOLUTION:
        out.append(out[-1] // 2)
    return out


def build_lods(
    model: Model,
    resolution: int | None = None,
    levels: int | None = None,
    keep: bool = False,
    previous: ModelPoints | None = None,
    bricks: bool = False,
    folder: Path = Path("."),
) -> ModelPoints:
    """Evaluate ``model`` at every level's resolution and build each level's point cloud, and with ``bricks`` its
    bricks (:mod:`realtime.bricks`); ``keep`` holds what a rebuild after an edit starts from
    (:attr:`ModelPoints.source`), and ``previous`` (built with ``keep``) is re-evaluated rather than evaluated anew,
    keeping the same (module docstring). A loose model's texture is read from ``folder``."""
    table = EditTable.of(model.edits)
    keep = keep or previous is not None  # a rebuild keeps what the next one starts from
    held = previous.source if previous is not None else None
    resolutions, clouds, stats, fields, atlas = level_resolutions(model, resolution, levels), [], [], [], []
    seeds = None
    for level, r in enumerate(resolutions):
        if held is not None and level < len(held[2]):
            field, s = reevaluate(held[2][level], held[0], model, r, (held[1], table))
        else:
            field, s = evaluate(model, r, table=table, keep_levels=keep)
        cloud, _ = build(field)
        if clouds and cloud.point_count * LOST_SURFACE < clouds[-1].point_count:
            break
        s.ClusterCount, s.BrickCount = cloud.cluster_total, cloud.brick_count
        clouds.append(cloud)
        stats.append(s)
        if keep:
            fields.append(field)
        if bricks:
            atlas.append(build_bricks(field))
        if level == 0 and model.style is not None:
            seeds = seeds_of(field, model.style)
    source = (model, table, tuple(fields)) if keep else None
    drawn = tuple(atlas) if bricks else None
    brush = None if model.style is None else brush_of(model.style, folder, f"model {model.name!r}")
    return ModelPoints(
        model.name, tuple(resolutions[: len(clouds)]), tuple(clouds), tuple(stats), source, drawn, seeds, model.style,
        brush,
    )  # fmt: skip

"""``claybench tune``: the Pareto of error against frame cost over a search space, and the settings it recommends.

The ground truth of each frame's instant is rendered once and cached (:func:`claybench.sequence.frame_references`);
every trial renders the sequence at that resolution and is scored against it (:mod:`tuning.objective`), where the
executor runs it (:mod:`shared_scene.executors`); the study and each trial's result are kept in the output folder,
so a tune stopped at any point continues when run again (:mod:`tuning.search`). The outputs are
:mod:`tuning.report`'s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from offline import ReferenceSettings
from shared_scene import Scene
from shared_scene.executors import executor
from shared_scene.files import check_targets
from tuning.objective import Problem
from tuning.report import OUTPUTS, write_outputs
from tuning.search import TuneResult, tune
from tuning.space import DEFAULT_SPACE, SearchSpace

from .events import Listener, Progressed, Section, Wrote, ignore
from .pipeline import Limits
from .sequence import frame_references


def tune_scene(
    scene: Scene,
    out_dir: Path,
    budget_ms: float,
    trials: int = 24,
    space: SearchSpace = DEFAULT_SPACE,
    frames: int = 12,
    warmup: int = 4,
    runs: int = 2,
    reference: ReferenceSettings = ReferenceSettings(spp=16, seeds=2, mesh_factor=1.0, scale=0.25),
    scheduler: str | None = None,
    processes: int = 0,
    sampler: str = "nsga2",
    folder: Path = Path("."),
    source: str = "scene",
    overwrite: bool = False,
    limits: Limits = Limits(),
    listen: Listener = ignore,
) -> TuneResult:
    """Tune ``scene``'s frame settings over ``space`` for ``trials`` trials at ``reference.scale`` × its resolution
    (the space's base settings take the reference's AO distance), writing the outputs to ``out_dir``."""
    out_dir = Path(out_dir)
    check_targets([out_dir / name for name in OUTPUTS], overwrite)
    space = SearchSpace(space.parameters, space.base.replace(ao_distance=reference.ao_distance))
    runner = executor(scheduler, processes)  # first: a scheduler that does not answer is refused before any work
    try:
        listen(Section(f"ground truth of {frames} frames"))
        cluster = runner if scheduler is not None else None  # the ground truth's seeds on the cluster too
        truth = frame_references(scene, reference, frames, space.base.frame_dt, folder, source, limits, listen, cluster)
        problem = Problem(
            scene.scaled(reference.scale), np.stack([r.radiance.mean for r in truth]),
            np.stack([r.radiance.variance for r in truth]), frames, warmup, runs,
        )  # fmt: skip
        count = "every grid point" if sampler == "grid" else f"{trials} trials"
        listen(Section(f"tune: {count} of {len(space.parameters)} parameters on {runner.describe()}"))
        result = tune(
            problem, space, trials, out_dir, runner, budget_ms, sampler,
            on_trial=lambda record, total: listen(Progressed("trials", record.number + 1, total)),
        )  # fmt: skip
    finally:
        runner.close()
    listen(Wrote(write_outputs(result, out_dir)))
    return result

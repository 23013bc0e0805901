"""``claybench tune``: the Pareto of error against frame cost over a search space, and the settings it recommends.

The ground truth of each frame's instant is rendered once and cached (:func:`claybench.pipeline.frame_references`);
every trial renders the sequence at that resolution and is scored against it and against its modelled reference
(:mod:`tuning.objective`; ``own.objective`` says which error the tune minimises), where the executor runs it
(:mod:`shared_scene.executors`); the study and each trial's result are kept in the output folder, so a tune stopped
at any point continues when run again (:mod:`tuning.search`). The outputs are :mod:`tuning.report`'s.
"""

from __future__ import annotations

from comparisons.pairing import scored_against
from realtime.memory import sequence_bytes
from shared_scene import Scene
from shared_scene.executors import DaskExecutor, executor
from shared_scene.files import check_targets
from tuning.objective import Problem
from tuning.report import OUTPUTS, write_outputs
from tuning.search import TuneResult, tune
from tuning.space import SearchSpace

from .events import Progressed, Section, Tuned, Wrote
from .jobs import Job, TruthJob, TuneJob
from .pipeline import frame_references, require_drawing_memory

PROBLEM_BYTES_PER_PIXEL_FRAME = 4 * 3 * 8  # a problem's reference, variance and modelled mean and variance, float64


def trial_bytes(view: Scene, own: TuneJob) -> int:
    """What the tune's trials hold at once on this machine but their points: each local worker's sequence
    (:mod:`realtime.memory`) and its copy of the problem, with the problem this process keeps."""
    w, h = view.camera.resolution
    problem = own.frames * w * h * PROBLEM_BYTES_PER_PIXEL_FRAME
    return _local_workers(own) * (sequence_bytes(w * h, own.frames, own.runs) + problem) + problem


def _local_workers(own: TuneJob) -> int:
    """The processes on this machine that render trials, each building its own points: a remote cluster's workers
    hold theirs elsewhere."""
    return {None: max(own.processes, 1), "local": DaskExecutor.LOCAL_WORKERS}.get(own.scheduler, 0)


def _trial_what(view: Scene, own: TuneJob) -> str:
    w, h = view.camera.resolution
    return f"the tune's trials of {own.frames} frames x {own.runs} runs at {w}x{h}"


def tune_scene(scene: Scene, job: Job, own: TuneJob) -> TuneResult:
    """Tune ``scene``'s frame settings over ``own.space`` for ``own.trials`` trials at ``own.reference.scale`` × its
    resolution (the space's base settings scored against the reference: :func:`comparisons.pairing.scored_against`),
    writing the outputs to ``job.out_dir``."""
    check_targets(job.targets(OUTPUTS), job.overwrite)
    reference = own.reference
    view = scene.scaled(reference.scale)
    require_drawing_memory(
        view.at(0.0), trial_bytes(view, own), job.limits.memory_bytes, _trial_what(view, own), _local_workers(own)
    )
    space = SearchSpace(own.space.parameters, scored_against(own.space.base, reference))
    runner = executor(own.scheduler, own.processes)  # first: a scheduler that does not answer is refused before work
    try:
        job.listen(Section(f"ground truth of {own.frames} frames"))
        cluster = runner if own.scheduler is not None else None  # the ground truth's seeds on the cluster too
        truth = frame_references(scene, job, TruthJob(reference, cluster), own.frames, space.base.frame_dt)
        problem = Problem.of(view, truth, own.warmup, own.runs, folder=job.folder)
        count = "every grid point" if own.sampler == "grid" else f"{own.trials} trials"
        what = f"{count} of {len(space.parameters)} parameters, objective {own.objective}, on {runner.describe()}"
        job.listen(Section(f"tune: {what}"))
        result = tune(
            problem, space, own.trials, job.out_dir, runner, own.budget_ms, own.sampler,
            on_trial=lambda record, total: job.listen(Progressed("trials", record.number + 1, total)),
            objective=own.objective,
        )  # fmt: skip
    finally:
        runner.close()
    job.listen(Wrote(write_outputs(result, job.out_dir)))
    job.listen(Tuned(result))
    return result

"""``claybench demo``: the main jobs on the built-in scenes, small enough for two cores in a few minutes.

The default scene: its models, PNG slices of its field, the evaluator, the realtime gbuffer, a small ground-truth
preview (:data:`DEMO_REFERENCE`) and the report of realtime against it; a short converging sequence of
:data:`DEMO_SCENE` (:data:`DEMO_SEQUENCE`) with TAA, the seed's colour clamp against the geometric mode, scored frame
by frame; and a small tune of the default scene (:data:`DEMO_TUNE`: every grid point of :data:`DEMO_SPACE`, this
process), with its Pareto. Each step prints what the command of its own would.
"""

from __future__ import annotations

from pathlib import Path

from comparisons.io import OUTPUTS as SCORE_OUTPUTS
from comparisons.temporal_report import REPORT as SEQUENCE_REPORT
from offline import ReferenceSettings
from offline.io import OUTPUTS as REFERENCE_OUTPUTS
from realtime.io import outputs as frame_outputs
from shared_scene import builtin
from shared_scene.files import check_targets
from tuning.report import OUTPUTS as TUNE_OUTPUTS
from tuning.report import REPORT as TUNE_REPORT
from tuning.space import Parameter, SearchSpace

from .events import EvaluatorRows, ModelsListed, Section
from .jobs import FrameJob, Job, SequenceJob, TruthJob, TuneJob
from .pipeline import compare, evaluator_rows, field_slices, ground_truth, realtime_frames, slice_targets
from .sequence import sequence, sequence_targets
from .tune import tune_scene

DEMO_REFERENCE = ReferenceSettings(spp=16, seeds=2, mesh_factor=0.5, scale=0.25)  # the preview of `claybench demo`
DEMO_SCENE = "seq_static"  # the demo's converging sequence, 16 frames x 2 runs in two TAA modes, scored:
DEMO_SEQUENCE = SequenceJob(frames=16, runs=2, modes=("clamp", "geometric"), reference=DEMO_REFERENCE)
DEMO_SPACE = SearchSpace(
    (Parameter("taa", "choice", choices=("clamp", "geometric")), Parameter("ao_rays", "choice", choices=(1, 4)))
)
DEMO_TUNE = TuneJob(  # the tune's sequence of the default scene, and its budget at 160×90
    budget_ms=250.0, space=DEMO_SPACE, frames=6, warmup=2, reference=DEMO_REFERENCE, sampler="grid"
)


def demo(job: Job = Job(Path("out/demo"))) -> list[Path]:
    """The demo (module docstring) into ``job.out_dir``; returns its reports: the frame's, the sequence's, the
    tune's."""
    out_dir, listen = job.out_dir, job.listen
    scene = builtin.get("default")
    listen(Section("claybench demo: the default scene"))
    listen(ModelsListed(scene))
    rt_dir, report_dir = out_dir / "report" / "realtime", out_dir / "report"
    targets = slice_targets(scene, out_dir) + [out_dir / "frame" / n for n in frame_outputs(1)]
    targets += [out_dir / "gt" / n for n in REFERENCE_OUTPUTS] + [rt_dir / n for n in frame_outputs(2)]
    targets += sequence_targets(out_dir / "sequence", DEMO_SEQUENCE)
    targets += [out_dir / "tune" / n for n in TUNE_OUTPUTS]
    check_targets(targets + [report_dir / n for n in SCORE_OUTPUTS], job.overwrite)
    field_slices(scene, job)
    listen(EvaluatorRows(evaluator_rows(scene, job), "evaluator: default scene"))
    listen(Section("realtime gbuffer (claybench frame default)"))
    _, points = realtime_frames(scene, job.into(out_dir / "frame"))
    listen(Section("ground-truth preview (claybench gt default for the full reference)"))
    truth = job.into(out_dir / "gt", source="default", folder=Path.cwd())
    reference = ground_truth(scene, truth, TruthJob(DEMO_REFERENCE))
    listen(Section("report: realtime against the ground-truth preview (claybench score default for the full one)"))
    preview = scene.scaled(DEMO_REFERENCE.scale)
    frames, _ = realtime_frames(preview, job.into(rt_dir), FrameJob(runs=2), points)
    report = compare(frames, reference, job.into(report_dir), sweep=(preview, points), scene=preview)
    listen(Section(f"a converging sequence (claybench sequence {DEMO_SCENE} --reference --modes clamp,geometric)"))
    sequence(builtin.get(DEMO_SCENE), job.into(out_dir / "sequence", source=DEMO_SCENE), DEMO_SEQUENCE)
    listen(Section("a small tune (claybench tune default --budget-ms ... for a real one)"))
    tune_scene(scene, job.into(out_dir / "tune", source="default"), DEMO_TUNE)
    return [report, out_dir / "sequence" / SEQUENCE_REPORT, out_dir / "tune" / TUNE_REPORT]

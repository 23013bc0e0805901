"""``claybench demo``: the main jobs on the built-in scenes, small enough for two cores in a few minutes.

The default scene: its models, PNG slices of its field, the evaluator, the realtime gbuffer, a small ground-truth
preview (:data:`DEMO_REFERENCE`) and the report of realtime against it; a short converging sequence of
:data:`DEMO_SEQUENCE` with TAA, the seed's colour clamp against the geometric mode, scored frame by frame; and a small
tune of the default scene over :data:`DEMO_SPACE` (every grid point, this process), with its Pareto.
"""

from __future__ import annotations

from pathlib import Path

from comparisons.io import OUTPUTS as SCORE_OUTPUTS
from comparisons.temporal_report import REPORT as SEQUENCE_REPORT
from offline import ReferenceSettings
from offline.io import OUTPUTS as REFERENCE_OUTPUTS
from realtime import FrameSettings
from realtime.io import outputs as frame_outputs
from shared_scene import builtin
from shared_scene.files import check_targets
from tuning.report import OUTPUTS as TUNE_OUTPUTS
from tuning.report import REPORT as TUNE_REPORT
from tuning.space import Parameter, SearchSpace

from .events import EvaluatorRows, Listener, ModelsListed, Section, ignore
from .pipeline import compare, evaluator_rows, field_slices, ground_truth, realtime_frames, slice_targets
from .sequence import sequence, sequence_targets
from .tune import tune_scene

DEMO_REFERENCE = ReferenceSettings(spp=16, seeds=2, mesh_factor=0.5, scale=0.25)  # the preview of `claybench demo`
DEMO_SEQUENCE, DEMO_FRAMES = "seq_static", 16  # the demo's converging sequence, 2 runs in two TAA modes
DEMO_SPACE = SearchSpace(
    (Parameter("taa", "choice", choices=("clamp", "geometric")), Parameter("ao_rays", "choice", choices=(1, 4)))
)
DEMO_TUNE_FRAMES, DEMO_BUDGET_MS = 6, 250.0  # the tune's sequence of the default scene, and its budget at 160×90


def demo(out_dir: Path = Path("out/demo"), overwrite: bool = False, listen: Listener = ignore) -> list[Path]:
    """The demo (module docstring) into ``out_dir``; returns its reports: the frame's, the sequence's, the tune's."""
    out_dir = Path(out_dir)
    scene = builtin.get("default")
    listen(Section("claybench demo: the default scene"))
    listen(ModelsListed(scene))
    rt_dir, report_dir = out_dir / "report" / "realtime", out_dir / "report"
    targets = slice_targets(scene, out_dir) + [out_dir / "frame" / n for n in frame_outputs(1)]
    targets += [out_dir / "gt" / n for n in REFERENCE_OUTPUTS] + [rt_dir / n for n in frame_outputs(2)]
    targets += sequence_targets(out_dir / "sequence", ["clamp", "geometric"], DEMO_FRAMES, 2, reference=True)
    targets += [out_dir / "tune" / n for n in TUNE_OUTPUTS]
    check_targets(targets + [report_dir / n for n in SCORE_OUTPUTS], overwrite)
    field_slices(scene, out_dir, listen)
    listen(EvaluatorRows(evaluator_rows(scene, listen=listen), "evaluator: default scene"))
    listen(Section("realtime gbuffer (claybench frame default)"))
    _, points = realtime_frames(scene, out_dir / "frame", overwrite=overwrite, listen=listen)
    listen(Section("ground-truth preview (claybench gt default for the full reference)"))
    reference = ground_truth(scene, out_dir / "gt", DEMO_REFERENCE, Path.cwd(), "default", overwrite, listen=listen)
    listen(Section("report: realtime against the ground-truth preview (claybench score default for the full one)"))
    preview = scene.scaled(DEMO_REFERENCE.scale)
    frames, _ = realtime_frames(preview, rt_dir, runs=2, points=points, overwrite=overwrite, listen=listen)
    report = compare(
        frames, reference, report_dir, sweep=(preview, points), overwrite=overwrite, listen=listen, scene=preview
    )
    listen(Section(f"a converging sequence (claybench sequence {DEMO_SEQUENCE} --reference --modes clamp,geometric)"))
    sequence(
        builtin.get(DEMO_SEQUENCE), out_dir / "sequence", FrameSettings(ao_distance=DEMO_REFERENCE.ao_distance),
        DEMO_FRAMES, 2, modes=["clamp", "geometric"], reference=DEMO_REFERENCE, source=DEMO_SEQUENCE,
        overwrite=overwrite, listen=listen,
    )  # fmt: skip
    listen(Section("a small tune (claybench tune default --budget-ms ... for a real one)"))
    tune_scene(
        scene, out_dir / "tune", DEMO_BUDGET_MS, space=DEMO_SPACE, frames=DEMO_TUNE_FRAMES, warmup=2,
        reference=DEMO_REFERENCE, sampler="grid", source="default", overwrite=overwrite, listen=listen,
    )  # fmt: skip
    return [report, out_dir / "sequence" / SEQUENCE_REPORT, out_dir / "tune" / TUNE_REPORT]

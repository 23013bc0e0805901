"""The library API: settings records name their results, stages over values equal the same stages read back from
their folders, the pipeline caches references, layers import forward only, and the README's snippet runs."""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
import sys
import typing
from pathlib import Path

import numpy as np
import pytest

from claybench import events, pipeline
from claybench.jobs import Job, ScoreJob, TruthJob
from comparisons import ScoreSettings, score
from comparisons.io import Appendix, write_scores
from comparisons.pairing import scored_against
from comparisons.shadows import shadow_scores
from offline import ReferenceSettings
from offline.io import read_reference
from offline.reference_cache import reference_key
from realtime import FrameSettings
from realtime.io import read_frames
from shared_scene import builtin
from shared_scene.errors import ClaybenchError, ClaybenchWarning

ROOT = Path(__file__).resolve().parents[1]
TINY = builtin.get("tiny")
TINY_VIEW = TINY.scaled(0.25)  # the frames of SMALL's scale
SMALL = ReferenceSettings(spp=3, seeds=2, mesh_factor=1.0, scale=0.25)  # no other test uses it: not cached yet


def changed(value):
    """A different valid value of a settings field."""
    return (not value) if isinstance(value, bool) else value * 2 if value else 1


@pytest.mark.parametrize("name", [f.name for f in dataclasses.fields(ReferenceSettings)])
def test_every_reference_setting_changes_the_cache_key(name):
    base = ReferenceSettings(scale=0.5)
    other = base.replace(**{name: changed(getattr(base, name))})
    assert reference_key(TINY, other, ROOT) != reference_key(TINY, base, ROOT)
    assert reference_key(TINY, ReferenceSettings(scale=0.5), ROOT) == reference_key(TINY, base, ROOT)


@pytest.mark.parametrize(
    "column, value",
    [("translation", (0.0, 0.0, 1e-6)), ("rotation", (0.0, 1.0, 0.0, 0.0)), ("scale", 0.5), ("blend", 0.07),
     ("albedo", (0.1, 0.2, 0.3)), ("roughness", 0.01), ("op", "subtract")],
)  # fmt: skip
def test_every_edit_column_changes_the_cache_key(column, value):
    model = TINY.models[0]
    edits = list(model.edits)
    edits[-1] = edits[-1].model_copy(update={column: value})
    changed_scene = TINY.model_copy(update={"models": (model.model_copy(update={"edits": tuple(edits)}),)})
    assert reference_key(changed_scene, SMALL, ROOT) != reference_key(TINY, SMALL, ROOT)


def test_the_environment_maps_bytes_change_the_cache_key(tmp_path):
    from shared_scene.imageio import write_exr
    from shared_scene.lights import EnvironmentMap

    scene = TINY.model_copy(update={"environment": EnvironmentMap(path="sky.exr")})
    keys = []
    for level in (0.5, 0.6):
        write_exr(tmp_path / "sky.exr", {c: np.full((4, 8), level) for c in "RGB"})
        keys.append(reference_key(scene, SMALL, tmp_path))
    assert keys[0] != keys[1]


def test_keys_follow_content_not_identity():
    assert FrameSettings().key() == FrameSettings().key() != FrameSettings(keep=0.5).key()
    assert FrameSettings().key() != ReferenceSettings().key()  # the class name is part of the key
    moved = TINY.model_copy(update={"camera": TINY.camera.model_copy(update={"fov_y": 41.0})})
    assert reference_key(moved, SMALL, ROOT) != reference_key(TINY, SMALL, ROOT)
    assert ScoreSettings(crop=(0, 4, 0, 4)).key() != ScoreSettings().key()


def test_settings_errors_name_the_field():
    with pytest.raises(ClaybenchError, match="ReferenceSettings.seeds"):
        ReferenceSettings(seeds=1)
    with pytest.raises(ClaybenchError, match="FrameSettings.footprint"):
        FrameSettings(footprint=9)
    with pytest.raises(ClaybenchError, match="crop"):
        ScoreSettings(crop=(1, 2, 3))


def fresh_python(code: str) -> list[str]:
    """The words ``code`` prints in a fresh interpreter (nothing imported before it)."""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr
    return run.stdout.split()


def test_importing_offline_neither_imports_realtime_nor_sets_a_variant():
    code = (
        "import sys, offline, offline.io, offline.reference_cache, mitsuba as mi; "
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'realtime'), mi.variant())"
    )
    assert fresh_python(code) == ["[]", "None"]


def test_a_scene_its_lights_and_its_bounds_need_no_drjit():
    """The records (the lights' included) and the field's bounds are NumPy: loading a scene imports no Dr.Jit (a
    light imports it when its realtime profile is first evaluated)."""
    code = (
        "import sys, shared_scene.lights; from shared_scene import builtin; builtin.get('head_1k').models[0].bounds(); "
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'drjit'))"
    )
    assert fresh_python(code) == ["[]"]


def test_layers_import_forward_only():
    """No module imports a layer above its own (DESIGN.md: shared_scene → realtime | offline → comparisons →
    tuning → claybench)."""
    rank = {"shared_scene": 0, "realtime": 1, "offline": 1, "comparisons": 2, "tuning": 3, "claybench": 4}
    pattern = re.compile(r"^\s*(?:from|import)\s+(\w+)", re.MULTILINE)
    for package, level in rank.items():
        for path in (ROOT / package).rglob("*.py"):
            for imported in pattern.findall(path.read_text()):
                if imported in rank and imported != package:
                    assert rank[imported] < level, f"{path.relative_to(ROOT)} imports {imported}"


def test_the_executor_interface_lies_below_the_reference_that_uses_it():
    """The reference types its executor with shared_scene's interface, which the local executor offers, and offline
    neither imports nor names anything of tuning."""
    from offline import render_reference
    from shared_scene.executors import Executor, LocalExecutor

    assert Executor in typing.get_args(typing.get_type_hints(render_reference)["executor"])
    local = LocalExecutor()
    assert isinstance(local, Executor) and list(local.map(abs, [-2, 3])) == [(0, 2), (1, 3)]
    for path in (ROOT / "offline").rglob("*.py"):
        assert "tuning" not in path.read_text(), path.relative_to(ROOT)


class Log(list):
    def __call__(self, event):
        self.append(event)

    def of(self, kind):
        return [e for e in self if isinstance(e, kind)]


@pytest.fixture(scope="module")
def pipeline_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("pipeline")
    log = Log()
    own = ScoreJob(reference=SMALL, runs=2, sweep=False)
    report = pipeline.score_scene(TINY, Job(out / "first", listen=log), own)
    again = Log()
    with pytest.MonkeyPatch.context() as mp:  # a cache hit renders nothing: rendering now would fail
        mp.setattr(pipeline, "render_reference", lambda *a, **k: pytest.fail("rendered a cached reference"))
        pipeline.score_scene(TINY, Job(out / "again", listen=again), own)
    return out, report, log, again


@pytest.mark.slow
def test_score_scene_writes_the_report_and_caches_the_reference(pipeline_run):
    out, report, log, again = pipeline_run
    assert report == out / "first" / "report.html" and report.is_file()
    assert not log.of(events.ReferenceCached) and len(log.of(events.ReferenceRendered)) == 1
    assert len(again.of(events.ReferenceCached)) == 1 and not again.of(events.ReferenceRendered)
    first = json.loads((out / "first" / "scores.json").read_text())
    assert first == json.loads((out / "again" / "scores.json").read_text())  # seeded: same inputs, same scores
    assert first["reference"]["scale"] == SMALL.scale and first["realtime"]["resolution"] == [160, 90]
    assert set(first["shadows"]) == {f"light_{k}" for k in range(len(TINY.lights))}
    assert all(0.0 <= s["disagree"] < 0.5 and s["pixels"] > 0 for s in first["shadows"].values())
    (frames,) = log.of(events.FramesRendered)
    assert frames.first_ms > 0 and frames.run_ms > 0 and len(log.of(events.PointsBuilt)) == 1


def test_the_realtime_frames_ao_rays_reach_the_references_ao_distance(pipeline_run):
    out, *_ = pipeline_run
    settings = json.loads((out / "first" / "realtime" / "frame.json").read_text())["settings"]
    assert settings["ao_distance"] == SMALL.ao_distance
    assert scored_against(FrameSettings(ao_distance=2.0), SMALL.replace(ao_distance=0.3)).ao_distance == 0.3


def test_an_unsupported_scene_is_refused_before_any_realtime_work(tmp_path, monkeypatch):
    """score and sequence --reference of a scene the ground truth cannot render fail on the field before a frame,
    a point cloud or a sequence is rendered."""
    from claybench import sequence
    from claybench.jobs import SequenceJob
    from shared_scene.lights import EnvironmentMap

    for module, name in ((pipeline, "render_frames"), (pipeline, "build_points"), (sequence, "render_sequence")):
        monkeypatch.setattr(module, name, lambda *a, **k: pytest.fail("rendered before the support check"))
    scene = TINY.model_copy(update={"environment": EnvironmentMap(path="missing.exr")})
    with pytest.raises(ClaybenchError, match="environment.path"):
        pipeline.score_scene(scene, Job(tmp_path / "score"), ScoreJob(reference=SMALL, runs=2, sweep=False))
    with pytest.raises(ClaybenchError, match="environment.path"):
        sequence.sequence(scene, Job(tmp_path / "sequence"), SequenceJob(frames=2, runs=2, reference=SMALL))


@pytest.mark.slow
def test_scores_from_values_equal_scores_of_the_folders_read_back(pipeline_run):
    out, _, log, _ = pipeline_run
    (rendered,) = log.of(events.ReferenceRendered)
    reference = read_reference(Path(rendered.reference.source))
    frames = read_frames(out / "first" / "realtime")
    assert reference.meta() == rendered.reference.meta()
    for name, plane in rendered.reference.channels().items():
        assert np.array_equal(plane, reference.channels()[name]), name
    from_folders = dataclasses.replace(score(frames, reference), shadows=shadow_scores(frames, TINY_VIEW)).to_json()
    written = json.loads((out / "first" / "scores.json").read_text())
    assert written.pop("sweeps") == {}  # the pipeline's appendix (tuning.sweep_report), after the scores
    assert from_folders == written


def test_a_damaged_cached_reference_is_rendered_again(pipeline_run):
    _, _, log, _ = pipeline_run
    (rendered,) = log.of(events.ReferenceRendered)
    exr = Path(rendered.reference.source) / "reference.exr"
    exr.write_bytes(exr.read_bytes()[:-64])
    again = Log()
    with pytest.warns(ClaybenchWarning, match="reference.exr"):
        healed = pipeline.cached_reference(TINY, Job(listen=again), TruthJob(SMALL))
    assert again.of(events.ReferenceRendered) and not again.of(events.ReferenceCached)
    assert np.array_equal(healed.channels()["R"], rendered.reference.channels()["R"])  # seeded: the same bits


def test_an_appendix_follows_the_scores_that_know_nothing_of_it(pipeline_run, tmp_path):
    """A layer above adds a section to a comparison's outputs: after the scores' keys in scores.json, as plain JSON,
    and after the frame report's sections; a key the scores hold is refused before anything is written."""
    out, _, log, _ = pipeline_run
    (rendered,) = log.of(events.ReferenceRendered)
    scores = score(read_frames(out / "first" / "realtime"), rendered.reference)
    extra = Appendix("extra", {"x": np.float64(0.5), "y": (np.inf, 1)}, [("Extra", "<p id='extra'>x</p>")])
    write_scores(scores, tmp_path / "a", appendices=[extra])
    doc = json.loads((tmp_path / "a" / "scores.json").read_text())
    assert list(doc)[-1] == "extra" and doc["extra"] == {"x": 0.5, "y": [None, 1]}
    page = (tmp_path / "a" / "report.html").read_text()
    assert page.index("<h2>Error maps") < page.index("<h2>Extra</h2><p id='extra'>x</p>") < page.index("id='scores'")
    with pytest.raises(ValueError, match="geometry"):
        write_scores(scores, tmp_path / "b", appendices=[Appendix("geometry", {})])
    assert not (tmp_path / "b").exists()


def test_compare_refuses_another_view(pipeline_run, tmp_path):
    out, _, log, _ = pipeline_run
    (rendered,) = log.of(events.ReferenceRendered)
    frames = read_frames(out / "first" / "realtime")
    wider = dataclasses.replace(rendered.reference, resolution=(161, 90))
    with pytest.raises(ClaybenchError, match="resolution"):
        pipeline.compare(frames, wider, Job(tmp_path / "cmp"))
    assert not (tmp_path / "cmp").exists()


@pytest.mark.slow
def test_the_readme_snippet_runs_as_written():
    readme = (ROOT / "README.md").read_text()
    section = readme[readme.index("## Python API") :]
    snippet = re.search(r"```python\n(.*?)```", section, re.DOTALL).group(1)
    run = subprocess.run([sys.executable, "-c", snippet], capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    holes = float(run.stdout.strip().splitlines()[-1])
    assert 0.0 <= holes < 0.02

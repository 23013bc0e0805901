"""The frame's stage contract (realtime.frame): a new stage is one module and one entry in STAGES, and is run,
timed, written and scored by name; the frame's layer names are the reference's stage names; the timers and stage
names the sweeps read are checked, never defaulted to 0 ms."""

from __future__ import annotations

import dataclasses

import drjit as dr
import numpy as np
import pytest

from comparisons import score
from offline import ReferenceSettings, render_reference
from offline.reference import Reference, stages
from realtime import FrameSettings, render_frames, render_sequence
from realtime.frame import STAGES, Output, Stage, frame_layers, stage_ms, stage_named
from realtime.frame.driver import run_frame
from realtime.frames import build_points
from realtime.io import read_frames, write_frames
from realtime.splat import SplatScene
from shared_scene import builtin
from shared_scene.errors import ClaybenchError
from shared_scene.layers import INDIRECT
from shared_scene.lights import EnvironmentMap, GradientSky, Point, Spot, Sun
from shared_scene.scene import Fog

TINY = builtin.get("tiny").scaled(0.2)
REFERENCE = ReferenceSettings(spp=4, seeds=2, mesh_factor=0.5, scale=0.2)


class AlbedoStage(Stage):
    """A toy stage: the surface's albedo as a layer ``toy`` (times ``gain``), 0 where nothing is drawn."""

    name = timer = "toy"

    def __init__(self, gain: float = 1.0):
        self.gain = gain

    def layers(self, scene) -> tuple[str, ...]:
        return ("toy",)

    def run(self, ctx) -> Output:
        return Output({"toy": ctx.surface.image(ctx.surface.albedo * self.gain)})


def with_toy(gain: float = 1.0) -> tuple[Stage, ...]:
    return (*STAGES[:-1], AlbedoStage(gain), STAGES[-1])  # before TAA, which resolves what the others wrote


@pytest.fixture(scope="module")
def reference_with_toy():
    """TINY's reference set with a stage ``toy``: its albedo AOV, rendered by Mitsuba."""
    ref = render_reference(builtin.get("tiny"), REFERENCE)
    albedo = ref.aovs.albedo.astype(np.float64)
    toy = Reference(albedo, ref.aov_variance.albedo.astype(np.float64), REFERENCE.spp, REFERENCE.seeds)
    return dataclasses.replace(ref, stages={**ref.stages, "toy": toy})


def test_a_toy_stage_runs_timed_written_and_scored(tmp_path, reference_with_toy):
    frames = render_frames(TINY, FrameSettings(), runs=2, stages=with_toy())
    assert all(t["toy"] > 0 for t in frames.meta["timing_ms"])
    covered = frames.runs[0].coverage
    np.testing.assert_allclose(frames.layers[0]["toy"][covered], frames.runs[0].albedo[covered], atol=1e-6)
    write_frames(frames, tmp_path)
    back = read_frames(tmp_path)
    np.testing.assert_array_equal(back.layers[1]["toy"], frames.layers[1]["toy"].astype(np.float32))
    right = score(frames, reference_with_toy).radiance["toy"]
    wrong = score(render_frames(TINY, FrameSettings(), runs=2, stages=with_toy(2.0)), reference_with_toy)
    assert right["rel_mse"] < 0.2 * wrong.radiance["toy"]["rel_mse"]  # the score tells a right layer from a wrong one


def test_a_toy_stage_runs_in_a_sequence_and_its_timer_is_known():
    scene = builtin.get("seq_static").scaled(0.1)
    frame = next(render_sequence(scene, FrameSettings(), frames=1, stages=with_toy()))
    assert "toy" in frame.raw[0] and frame.timing_ms[0]["toy"] > 0
    assert stage_ms(frame.timing_ms[0], ["toy"], scene, with_toy()) == frame.timing_ms[0]["toy"]
    with pytest.raises(ClaybenchError, match="timers toy: no frame stage declares them"):
        stage_ms(frame.timing_ms[0], ["direct"], scene)


def test_an_unknown_stage_name_is_an_error_not_zero_ms():
    with pytest.raises(ClaybenchError, match="no frame stage 'shadows'"):
        stage_named("shadows")
    with pytest.raises(ClaybenchError, match="no frame stage 'aoo'"):
        stage_ms({"ao": 3.0}, ["aoo"], TINY)


def test_a_stage_timing_a_part_it_does_not_declare_is_refused():
    class Sloppy(Stage):
        name, timer = "sloppy", None

        def timers(self, scene):
            return ("sloppy.a", "sloppy.b")

        def run(self, ctx):
            with ctx.times("sloppy.c"):
                dr.eval(dr.zeros(type(ctx.surface.depth), 4))
            return Output()

    points = SplatScene.of(build_points(TINY))
    with pytest.raises(RuntimeError, match="'sloppy' timed sloppy.c"):
        run_frame(points, TINY, FrameSettings(), 0, 0, stages=(Sloppy(),))


def test_stages_read_the_products_of_those_before():
    """Each stage's run sees the context of the stages before it: the visibility sees the maps, the shading the
    visibility, the radiance is the sum of the shares."""
    points = SplatScene.of(build_points(TINY))
    run = run_frame(points, TINY, FrameSettings(ao=False, fog=False), 0, 0)
    assert set(run.products) == {"shadow.maps", "shadow.lookup", "direct", "shadow.planes"}
    assert set(run.products["shadow.lookup"]) == set(run.products["shadow.maps"])
    assert run.shares == ("direct",)
    lights = sum(run.layers[f"direct.light_{k}"] for k in range(len(TINY.lights)))
    np.testing.assert_array_equal(run.layers["radiance"].numpy(), lights.numpy())


def test_the_frames_layers_are_the_references_stages():
    """For a scene with every light type, an environment and fog, the layers the stages write are exactly the
    reference's stages (and AO), so every layer is scored against the stage of its name."""
    scene = builtin.get("tiny").model_copy(
        update={
            "lights": (Sun(), Spot(position=(1, 2, 1), direction=(-1, -2, -1)), Point(position=(0, 1.5, 1))),
            "environment": GradientSky(),
            "fog": Fog(),
        }
    )
    reference = set(stages(scene, ".", max_depth=2)) | {"AO"}
    assert set(frame_layers(scene)) == reference and INDIRECT in reference
    assert {name for name in frame_layers(scene) if name.startswith("direct.")} == {
        "direct.light_0", "direct.light_1", "direct.light_2", "direct.environment"
    }  # fmt: skip
    assert EnvironmentMap.sidecar == "path" and GradientSky.sidecar is None


def test_stage_names_and_timers_are_unique():
    names = [s.name for s in STAGES]
    assert len(names) == len(set(names))
    scene = builtin.get("default")
    timers = [t for s in STAGES for t in s.timers(scene)]
    assert len(timers) == len(set(timers)) and "splat" not in timers and "surface" not in timers

"""Sequences (realtime.sequence, claybench sequence): animated models evaluated again per frame, and the command's
outputs."""

from __future__ import annotations

import json

import numpy as np
from browser import assert_healthy

from realtime.lod import build_lods
from realtime.sequence import ScenePoints
from shared_scene import builtin
from shared_scene.scene import Model


def _clouds(points) -> list[tuple]:
    return [(c.voxel_size, c.geometry.numpy(), c.material.numpy(), c.cluster_count.numpy()) for c in points.levels]


def test_an_animated_model_is_evaluated_again_and_matches_its_edits_built_from_scratch():
    """At a key's instant, the lion's points (rebuilt by the sequence from its previous build because its jaw moved)
    equal the points of a model built anew from the key's values; the models that do not move are not rebuilt."""
    scene = builtin.get("seq_lion_mouth")
    lion = next(m for m in scene.models if m.animated)
    t = lion.animation[0].keys[2].time
    held = ScenePoints({lion.name})
    first = held.update(scene.at(0.0))
    before = held.models[lion.name][1]
    rebuilt = held.update(scene.at(t))
    assert set(first) == {m.name for m in scene.models} and set(rebuilt) == {lion.name}
    edits = list(lion.edits)
    for track in lion.animation:
        key = next(k for k in track.keys if k.time == t)
        values = {name: getattr(key, name) for name in key.properties()}
        edits[track.edit] = type(edits[track.edit]).model_validate({**dict(edits[track.edit]), **values})
    fresh = Model(name=lion.name, edits=tuple(edits), voxel_size=lion.voxel_pitch())
    got, expected = _clouds(held.models[lion.name][1]), _clouds(build_lods(fresh))
    assert len(got) == len(expected)
    for a, b in zip(got, expected, strict=True):
        assert a[0] == b[0] and all(np.array_equal(x, y) for x, y in zip(a[1:], b[1:], strict=True))
    assert not np.array_equal(_clouds(before)[0][1], got[0][1])  # the mouth did move
    assert all(0 < s.ReusedBlocks < s.BlockCount for s in held.models[lion.name][1].stats)  # re-evaluated in part


def test_sequence_command_writes_frames_video_and_scores_against_per_frame_truth(tmp_path):
    """``claybench sequence seq_static --reference`` in two modes: an EXR per run and frame (the TAA output, the
    frame alone, motion vectors, history), an MP4 of the right size and frame count, ``sequence.json``, and the
    scores against the ground truth (one render: the scene does not move), whose MSE splits into bias² + noise, the
    radiance's and the resolved coverage's."""
    import imageio_ffmpeg
    from typer.testing import CliRunner

    from claybench.cli import app
    from shared_scene.imageio import read_exr

    out = tmp_path / "seq"
    args = ["sequence", "seq_static", "--frames", "6", "--runs", "2", "--modes", "clamp,geometric", "--reference"]
    args += ["--spp", "2", "--seeds", "2", "--mesh-factor", "0.5", "--scale", "0.125", "--out", str(out)]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    planes = read_exr(out / "geometric" / "run_1" / "frame_0005.exr")
    for name in ("R", "raw.R", "motion.X", "motion.Y", "history", "Z", "instance", "taa.coverage"):
        assert name in planes
    assert planes["history"].mean() > 0.9 and np.abs(planes["motion.X"]).max() < 1e-3  # a static scene
    reader = imageio_ffmpeg.read_frames(str(out / "clamp" / "preview.mp4"))
    meta = next(reader)
    assert meta["size"] == (160, 46) and sum(1 for _ in reader) == 6  # frame alone | TAA, 80×45 each, made even
    meta = json.loads((out / "geometric" / "sequence.json").read_text())
    assert meta["frames"] == 6 and meta["settings"]["taa"] == "geometric" and len(meta["per_frame"]) == 6
    scores = json.loads((out / "sequence_scores.json").read_text())
    assert set(scores) == {"clamp", "geometric"}
    curves = scores["geometric"]["curves"]
    assert np.allclose(np.add(curves["bias2"], curves["noise"]), curves["mse"], rtol=1e-6)
    coverage = scores["geometric"]["coverage"]  # the coverage TAA resolved, against the reference's
    assert np.allclose(np.add(coverage["bias2"], coverage["noise"]), coverage["mse"], rtol=1e-6)
    assert scores["geometric"]["summary"]["coverage_final_noise"] == coverage["noise"][-1]
    assert "<video" in (out / "sequence_report.html").read_text()
    for mode in ("clamp", "geometric"):  # each mode's line: its floor, flicker and ghosting
        assert f"{mode}: final MSE" in r.output and "no disoccluded pixels" in r.output  # a static scene
    assert_healthy(out / "sequence_report.html", images=3)
    again = CliRunner().invoke(app, args)
    assert again.exit_code == 2 and "--overwrite" in again.output


def test_frame_and_gt_at_one_frame_of_a_moving_scene_compare_and_other_frames_are_refused(tmp_path):
    """``frame --frame 6`` and ``gt --frame 6`` of a scene whose instances move render the same instant: compare
    scores them; the ground truth of frame 0 is refused as a different instant."""
    from typer.testing import CliRunner

    from claybench.cli import app

    def cli(*args):
        return CliRunner().invoke(app, [str(a) for a in args])

    common = ("seq_disocclusion", "--scale", 0.1)
    assert cli("frame", *common, "--frame", 6, "--runs", 2, "--out", tmp_path / "rt").exit_code == 0
    truth = ("--spp", 2, "--seeds", 2, "--mesh-factor", 0.5)
    for f in (0, 6):
        r = cli("gt", *common, *truth, "--frame", f, "--out", tmp_path / f"gt{f}")
        assert r.exit_code == 0, r.output
    assert json.loads((tmp_path / "gt6" / "reference.json").read_text())["identity"]["time"] == 6 / 30
    ok = cli("compare", tmp_path / "rt", tmp_path / "gt6", "--out", tmp_path / "cmp")
    assert ok.exit_code == 0, ok.output
    refused = cli("compare", tmp_path / "rt", tmp_path / "gt0", "--out", tmp_path / "cmp0")
    assert refused.exit_code == 2 and "different instants" in refused.output


def test_sequence_modes_are_checked_before_any_frame(tmp_path):
    """``--modes`` takes TAA modes (or ``all``); an unknown one is exit code 2 naming the field, nothing written."""
    from typer.testing import CliRunner

    from claybench.cli import app
    from claybench.jobs import SequenceJob
    from realtime.settings import TAA_MODES

    r = CliRunner().invoke(app, ["sequence", "tiny", "--modes", "clamp,blurry", "--out", str(tmp_path / "s")])
    assert r.exit_code == 2 and "SequenceJob.modes: blurry" in r.output and not (tmp_path / "s").exists()
    assert CliRunner().invoke(app, ["sequence", "tiny", "--modes", ",", "--out", str(tmp_path / "s")]).exit_code == 2
    assert SequenceJob(modes=TAA_MODES).taa_modes == list(TAA_MODES) and SequenceJob().taa_modes == ["geometric"]

"""The command line: tables and --json, built-in names accepted for FILE, exit code 2 without a traceback."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from claybench.cli import app
from shared_scene import builtin, load
from shared_scene.imageio import read_exr

runner = CliRunner()


def cli(*args):
    return runner.invoke(app, list(map(str, args)))


def test_validate_a_builtin_by_name():
    r = cli("validate", "tiny")
    assert r.exit_code == 0 and "valid" in r.output


def test_bad_file_exits_2_naming_file_and_field_without_traceback(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(
        json.dumps(
            {
                "models": [{"name": "m", "resolution": 64, "edits": [{"type": "torus", "minor_radius": 0}]}],
                "instances": [{"model": "m"}],
            }
        )
    )
    run = subprocess.run(
        [sys.executable, "-m", "claybench.cli", "validate", str(bad)], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 2
    assert f"{bad}: models[0].edits[0].minor_radius: must be > 0" in run.stderr.replace("\n", "")
    assert "Traceback" not in run.stderr + run.stdout


def test_unknown_name_exits_2():
    r = cli("info", "no_such_scene")
    assert r.exit_code == 2 and "not a built-in scene" in r.output


def test_info_json_matches_the_scene():
    r = cli("info", "tiny", "--json")
    assert r.exit_code == 0
    summary = json.loads(r.stdout)
    scene = builtin.get("tiny")
    assert summary["edit_count"] == scene.edit_count()
    assert [m["name"] for m in summary["models"]] == [m.name for m in scene.models]


def test_scenes_json_lists_every_builtin_with_its_size():
    r = cli("scenes", "--json")
    assert r.exit_code == 0
    rows = {row["name"]: row for row in json.loads(r.stdout)}
    assert set(rows) == set(builtin.names())
    for name, row in rows.items():
        assert row["edit_count"] == builtin.get(name).edit_count()


def test_schema_is_a_json_schema_of_the_scene_format():
    r = cli("schema")
    schema = json.loads(r.stdout)
    assert schema["title"] == "Scene" and "models" in schema["properties"]
    assert "Ellipsoid" in schema["$defs"] and "Stroke" in schema["$defs"]


def test_export_writes_an_editable_copy_and_refuses_to_overwrite(tmp_path):
    target = tmp_path / "head.json"
    assert cli("export", "head_1k", target).exit_code == 0
    assert load(target) == builtin.get("head_1k")
    assert list(tmp_path.glob("*.npz")), "a large model should go to a sidecar"
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    r = cli("export", "head_1k", target)
    assert r.exit_code == 2 and "already exists" in r.output
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


@pytest.mark.slow
def test_demo_writes_slices_and_a_ground_truth_preview(tmp_path):
    r = cli("demo", "--out", tmp_path)
    assert r.exit_code == 0, r.output
    pngs = sorted(tmp_path.glob("slice_*.png"))
    assert len(pngs) == 3 * len(builtin.get("default").models)
    channels = read_exr(tmp_path / "gt" / "reference.exr")
    assert channels["R"].shape == (90, 160) and "fog.R" in channels and "direct.light_1.var.G" in channels
    assert 0.2 < channels["coverage"].mean() < 0.8 and np.all(channels["var.R"] >= 0)  # sky above, no fog box
    scores = json.loads((tmp_path / "report" / "scores.json").read_text())
    assert scores["geometry"]["mean"]["holes"] < 0.01
    assert set(scores["sweeps"]) == {"lod_bias", "keep", "jitter", "fog_samples", "ao_rays", "ao_trace"}
    assert str((tmp_path / "report" / "report.html").resolve()) in r.output.replace("\n", "")
    assert "ground-truth meshes" in r.output and "160x90" in r.output
    gbuffer = read_exr(tmp_path / "frame" / "gbuffer_0.exr")
    assert gbuffer["Z"].shape == (360, 640) and gbuffer["instance"].dtype == np.uint32
    assert 0.2 < gbuffer["coverage"].mean() < 1.0 and "splats kept" in r.output
    assert "fog.R" in gbuffer and "AO" in gbuffer and "direct.environment.R" in gbuffer
    assert {"radiance", "fog", "direct.light_0", "direct.environment"} <= set(scores["radiance"])  # every stage
    ao = scores["ao"]  # scored against the reference's AO, bias and noise apart
    assert ao["pixels"] > 1000 and abs(ao["mean"] - ao["reference_mean"]) < 0.1 and ao["decomposition"]["noise"] > 0
    fog = scores["sweeps"]["fog_samples"]  # more equi-angular samples: less noise, the same bias
    assert [r["value"] for r in fog] == [1, 2, 4] and fog[2]["noise"] < fog[0]["noise"]
    rays = scores["sweeps"]["ao_rays"]  # more AO rays: less AO noise, and less sky-light noise
    assert [r["value"] for r in rays] == [1, 2, 4, 8] and rays[3]["noise"] < rays[0]["noise"] / 3
    assert rays[3]["sky_noise"] < rays[0]["sky_noise"]
    assert [r["value"] for r in scores["sweeps"]["ao_trace"]] == ["both", "cascades", "zbuffer"]
    page = (tmp_path / "report" / "report.html").read_text()
    assert "Each stage across the runs" in page and "direct.environment bias" in page and "AO noise" in page
    sequence = json.loads((tmp_path / "sequence" / "sequence_scores.json").read_text())
    for mode in ("clamp", "geometric"):  # the converging sequence: the error falls from its first frame
        assert (
            sequence[mode]["frames"] == 16 and sequence[mode]["curves"]["mse"][-1] < sequence[mode]["curves"]["mse"][0]
        )
    assert (tmp_path / "sequence" / "error_over_frames.png").stat().st_size > 1000
    assert "<video" in (tmp_path / "sequence" / "sequence_report.html").read_text()
    tuned = json.loads((tmp_path / "tune" / "pareto.json").read_text())  # the small tune: every grid point, once
    assert len(tuned["trials"]) == 5 and all(t["metrics"]["ms"] > 0 for t in tuned["trials"])
    assert str((tmp_path / "tune" / "tune_report.html").resolve()) in r.output.replace("\n", "")
    printed = r.output.replace("\n", " ")  # the sequence's and the tune's results, as their commands print them
    assert "clamp: final MSE" in printed and "geometric: final MSE" in printed and "no disoccluded pixels" in printed
    assert "Pareto front on" in printed and "defaults (trial 0): relMSE" in printed
    assert "recommended (trial" in printed or "nothing recommended" in printed
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    assert cli("demo", "--out", tmp_path).exit_code == 2  # second run refuses without --overwrite
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before


def test_eval_prints_the_seed_table_and_writes_json(tmp_path):
    target = tmp_path / "eval.json"
    r = cli("eval", "tiny", "--resolution", 32, "--json", target)
    assert r.exit_code == 0, r.output
    assert "CullingEfficiency" in r.output and "TimePerPrimPerBlock" in r.output
    (row,) = json.loads(target.read_text())
    assert row["Model"] in {m.name for m in builtin.get("tiny").models}
    assert row["ElementCount"] == builtin.get("tiny").edit_count()
    assert row["BlockEvalCount"] <= row["ElementCount"] * row["BlockCount"]
    assert 0 < row["BrickCount"] <= row["BlockCount"] and 0 < row["ClusterCount"] <= row["BrickCount"]
    assert "ClusterCount" in r.output and "BrickCount" in r.output
    assert cli("eval", "tiny", "--model", "nope").exit_code == 2


def test_frame_writes_the_gbuffer_and_refuses_to_overwrite(tmp_path):
    r = cli("frame", "tiny", "--out", tmp_path, "--seed", 3, "--runs", 2, "--frame", 2, "--footprint", 3)
    assert r.exit_code == 0, r.output
    assert "point clouds" in r.output and "per stage (ms, mean of 2 runs): splat" in r.output
    meta = json.loads((tmp_path / "frame.json").read_text())
    lights = builtin.get("tiny").lights
    passes = {f"shadow.light_{k}" if light.type == "sun" else "shadow.ism" for k, light in enumerate(lights)}
    lookups = {f"shadow.lookup_{k}" for k in range(len(lights))}
    expected = {
        "splat",
        "surface",
        "shading",
        "shadow.planes",
        "ao.voxels",
        "ao",
        "bounce",
        "environment",
        *passes,
        *lookups,
    }
    assert [set(run) for run in meta["timing_ms"]] == [expected] * 2
    assert all(v > 0 for run in meta["timing_ms"] for v in run.values())
    assert meta["seeds"] == [3, 4] and meta["frame"] == 2 and meta["settings"]["footprint"] == 3
    assert len(meta["instance_voxel"]) == len(builtin.get("tiny").instances)
    gbuffer = read_exr(tmp_path / "gbuffer_1.exr")
    assert {
        "Z",
        "N.X",
        "N.Y",
        "N.Z",
        "albedo.R",
        "albedo.G",
        "albedo.B",
        "roughness",
        "coverage",
        "instance",
        "point",
    } <= set(gbuffer)
    covered = gbuffer["coverage"] > 0
    assert covered.any() and np.all(gbuffer["Z"][covered] > 0) and np.all(gbuffer["point"][~covered] == 0xFFFFFFFF)
    for k in range(len(lights)):  # each light's visibility: in [0, 1], and no direct light of it where it is 0
        v, direct = gbuffer[f"V.light_{k}"], gbuffer[f"direct.light_{k}.R"]
        assert v.min() >= 0.0 and v.max() <= 1.0 and (v[covered] == 0).any() and (v[covered] == 1).any()
        assert np.all(direct[covered & (v == 0)] == 0) and np.all(direct[covered & (v == 1)] >= 0)
        assert direct[covered & (v == 1)].mean() > 0
    assert (tmp_path / "albedo.png").is_file() and (tmp_path / "normal.png").is_file()
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert cli("frame", "tiny", "--out", tmp_path).exit_code == 2
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    assert cli("frame", "tiny", "--out", tmp_path / "x", "--footprint", 9).exit_code == 2


@pytest.mark.slow
def test_gt_writes_the_reference_exr_with_its_variance(tmp_path):
    from shared_scene.imageio import read_exr

    r = cli("gt", "tiny", "--spp", 2, "--seeds", 2, "--out", tmp_path)
    assert r.exit_code == 0, r.output
    planes = read_exr(tmp_path / "reference.exr")
    expected = {
        "R",
        "G",
        "B",
        "var.R",
        "var.G",
        "var.B",
        "AO",
        "var.AO",
    }
    aovs = {"Z", "N.X", "N.Y", "N.Z", "albedo.R", "albedo.G", "albedo.B", "roughness", "coverage"}
    expected |= aovs | {f"var.{a}" for a in aovs}
    scene = builtin.get("tiny")
    stages = [f"direct.light_{i}" for i in range(len(scene.lights))] + ["direct.environment"]
    stages += ["fog"] if scene.fog is not None else []
    stages += ["indirect"]
    expected |= {f"{stage}.{v}{c}" for stage in stages for v in ("", "var.") for c in "RGB"}
    expected |= {f"residual.var.{c}" for c in "RGB"}  # the residual's variance; its mean follows from the stages
    assert set(planes) == expected
    w, h = builtin.get("tiny").camera.resolution
    assert planes["R"].shape == (h, w)
    assert (planes["var.R"] >= 0).all() and planes["var.R"].max() > 0
    assert 0 < planes["coverage"].mean() < 1 and (planes["Z"][planes["coverage"] == 1] > 0).all()
    assert (tmp_path / "radiance.png").exists()
    meta = json.loads((tmp_path / "reference.json").read_text())
    assert meta["format"] == "claybench-reference" and meta["spp"] == 2 and meta["seeds"] == 2
    assert cli("gt", "tiny", "--spp", 1, "--seeds", 2, "--out", tmp_path).exit_code == 2  # no silent overwrite
    assert cli("gt", "tiny", "--seeds", 1, "--out", tmp_path / "x").exit_code == 2  # one seed has no variance


def folder_bytes(folder) -> dict:
    """Each file's bytes; ``frame.json`` without its wall times (``timing_ms``), which no seed fixes."""
    out = {p.name: p.read_bytes() for p in sorted(folder.iterdir())}
    if "frame.json" in out:
        meta = json.loads(out["frame.json"])
        assert all(set(run) >= {"splat"} for run in meta.pop("timing_ms"))
        out["frame.json"] = json.dumps(meta, sort_keys=True).encode()
    return out


def test_frame_and_gt_give_the_same_bits_for_the_same_seed(tmp_path):
    for name in ("a", "b"):
        assert cli("frame", "tiny", "--scale", 0.25, "--runs", 2, "--out", tmp_path / name).exit_code == 0
    assert folder_bytes(tmp_path / "a") == folder_bytes(tmp_path / "b")
    assert cli("frame", "tiny", "--scale", 0.25, "--seed", 7, "--out", tmp_path / "c").exit_code == 0
    assert (tmp_path / "c" / "gbuffer_0.exr").read_bytes() != (tmp_path / "a" / "gbuffer_0.exr").read_bytes()
    args = ("gt", "tiny", "--spp", 2, "--seeds", 2, "--scale", 0.25, "--mesh-factor", 1)
    for name in ("g1", "g2"):
        assert cli(*args, "--out", tmp_path / name).exit_code == 0
    assert folder_bytes(tmp_path / "g1") == folder_bytes(tmp_path / "g2")


def test_overwrite_replaces_and_a_refusal_changes_no_byte(tmp_path):
    args = ("gt", "tiny", "--seeds", 2, "--scale", 0.25, "--mesh-factor", 1, "--out", tmp_path)
    assert cli(*args, "--spp", 2).exit_code == 0
    before = folder_bytes(tmp_path)
    r = cli(*args, "--spp", 3)
    assert r.exit_code == 2 and "--overwrite" in r.output and folder_bytes(tmp_path) == before
    assert cli(*args, "--spp", 3, "--overwrite").exit_code == 0
    assert json.loads((tmp_path / "reference.json").read_text())["spp"] == 3
    assert folder_bytes(tmp_path)["reference.exr"] != before["reference.exr"]


def test_frame_takes_any_frame_setting_and_refuses_unknown_ones(tmp_path):
    r = cli("frame", "tiny", "--out", tmp_path, "--set", "ao_rays=2", "--set", "ao_trace=zbuffer", "--set", "fog=no")
    assert r.exit_code == 0, r.output
    settings = json.loads((tmp_path / "frame.json").read_text())["settings"]
    assert settings["ao_rays"] == 2 and settings["ao_trace"] == "zbuffer" and settings["fog"] is False
    for bad, words in (("ao_rayz=2", "not NAME=VALUE"), ("ao_rays=two", "is not a int"), ("ao_rays=3", "ao_rays")):
        r = cli("frame", "tiny", "--out", tmp_path / "bad", "--set", bad)
        assert r.exit_code == 2 and words in r.output and "Traceback" not in r.output, r.output
    assert not (tmp_path / "bad").exists()


def test_a_flag_typed_at_its_default_overrides_the_settings_file(tmp_path, monkeypatch):
    """Precedence: the defaults, then the --settings file, then the flags typed (one typed at its default value too),
    then each --set; a flag not typed leaves the file's value."""
    from claybench import pipeline
    from realtime import FrameSettings

    ran = []
    monkeypatch.setattr(pipeline, "realtime_frames", lambda scene, job, own: ran.append(own))
    path = tmp_path / "settings.json"
    FrameSettings(footprint=3, lod_bias=1.0, jitter=False, keep=0.5).write(path)
    common = ("frame", "tiny", "--settings", path, "--out", tmp_path / "out")
    assert cli(*common).exit_code == 0
    assert cli(*common, "--footprint", 2, "--jitter", "--set", "keep=0.75").exit_code == 0
    assert cli(*common, "--footprint", 2, "--set", "footprint=4").exit_code == 0
    from_file, typed, assigned = (own.settings for own in ran)
    assert (from_file.footprint, from_file.lod_bias, from_file.jitter, from_file.keep) == (3, 1.0, False, 0.5)
    assert (typed.footprint, typed.lod_bias, typed.jitter, typed.keep) == (2, 1.0, True, 0.75)
    assert assigned.footprint == 4


def test_a_bug_is_exit_1_in_one_line_and_its_traceback_is_behind_debug(monkeypatch):
    """An exception that is not claybench's own error is an internal error: exit code 1, one line naming it and
    pointing at --debug; with --debug the exception itself comes through."""
    import claybench.cli

    def broken(*_):
        raise ZeroDivisionError("the bug")

    monkeypatch.setattr(claybench.cli.a, "open_scene", broken)
    r = cli("validate", "tiny")
    assert r.exit_code == 1
    (line,) = r.output.strip().splitlines()
    assert line.startswith("internal error (a bug in claybench): ZeroDivisionError: the bug") and "--debug" in line
    debug = cli("--debug", "validate", "tiny")
    assert isinstance(debug.exception, ZeroDivisionError) and "internal error" not in debug.output


def test_the_frame_jitter_is_halton_2_3_rotated_by_the_seed():
    """Frame f's jitter is the Halton (2, 3) point of f + 1 (1/2, 1/3; 1/4, 2/3; 3/4, 1/9; 1/8, 4/9 …), shifted by a
    per-seed rotation modulo 1, less ½."""
    from realtime.sampling import frame_jitter

    halton = [(1 / 2, 1 / 3), (1 / 4, 2 / 3), (3 / 4, 1 / 9), (1 / 8, 4 / 9), (5 / 8, 7 / 9), (3 / 8, 2 / 9)]
    for seed in (0, 7):
        rotation = np.array(frame_jitter(seed, -1)) + 0.5  # Halton of 0 is (0, 0): the rotation alone
        for f, point in enumerate(halton):
            expected = (np.array(point) + rotation) % 1.0 - 0.5
            np.testing.assert_allclose(frame_jitter(seed, f), expected, atol=1e-12)
    assert frame_jitter(0, 0) != frame_jitter(7, 0)


def test_gt_prints_its_plan_and_refuses_one_beyond_max_hours(tmp_path):
    """``gt`` times a 1-spp pilot, prints the plan (seeds × the radiance's and the one-bounce pass's spp over the
    pixels, each stage's expected noise floor) and refuses a plan above --max-hours before its first pass: exit 2,
    nothing written."""
    args = ["gt", "tiny", "--spp", "64", "--seeds", "2", "--scale", "0.05", "--mesh-factor", "0.5"]
    r = cli(*args, "--max-hours", "1e-9", "--out", tmp_path / "gt")
    assert r.exit_code == 2, r.output
    assert "plan: 2 seeds x (radiance 64 spp in 2 passes, one-bounce stages" in r.output
    assert "chosen by the pilot) over 576 pixels" in r.output and "expected noise floors" in r.output
    assert "above --max-hours 1e-09" in r.output and "samples/s measured on a 1-spp pilot" in r.output
    assert not (tmp_path / "gt" / "reference.exr").exists()


def test_gt_takes_a_scheduler_and_refuses_one_that_does_not_answer(tmp_path, monkeypatch):
    monkeypatch.setattr("shared_scene.executors.CONNECT_SECONDS", 1.0)  # the wait, not its length, is what is tested
    r = cli("gt", "tiny", "--scale", "0.05", "--scheduler", "tcp://127.0.0.1:9", "--out", tmp_path / "gt")
    assert r.exit_code == 2 and "no Dask scheduler answered within 1 s" in r.output
    assert not (tmp_path / "gt").exists()


def test_a_scene_that_does_not_move_renders_one_reference_for_all_its_frames(monkeypatch):
    """frame_references asks for the ground truth of instant 0 alone for a static scene, of each frame's instant
    for a moving one, every instant after the first at the one-bounce count the first's pilot chose."""
    from types import SimpleNamespace

    import claybench.pipeline as pipeline
    from claybench.jobs import Job, TruthJob

    asked = []

    def cached(scene, job, truth):
        asked.append((truth.settings.time, truth.settings.one_bounce_spp))
        return SimpleNamespace(settings=truth.settings.replace(one_bounce_spp=truth.settings.one_bounce_spp or 7))

    monkeypatch.setattr(pipeline, "cached_reference", cached)
    pipeline.frame_references(builtin.get("seq_static"), Job(), TruthJob(), 5, 0.1)
    assert asked == [(0.0, 0)]
    asked.clear()
    pipeline.frame_references(builtin.get("seq_orbit"), Job(), TruthJob(), 3, 0.1)
    assert [t for t, _ in asked] == pytest.approx([0.0, 0.1, 0.2]) and [n for _, n in asked] == [0, 7, 7]

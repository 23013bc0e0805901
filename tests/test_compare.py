"""Comparisons: geometry scores on constructed gbuffers, scoring a scene end to end, and the report in Chromium."""

from __future__ import annotations

import base64
import html
import io
import json
import re
import subprocess
from html.parser import HTMLParser

import numpy as np
import pytest
from browser import FLAGS, assert_healthy, chromium, page_health, playwright
from PIL import Image
from typer.testing import CliRunner

from claybench import pipeline
from claybench.cli import app
from claybench.jobs import Job, ScoreJob
from comparisons.geometry import decompositions, score_geometry, score_run
from offline import ReferenceSettings
from shared_scene import builtin
from shared_scene.imageio import linear_to_srgb

runner = CliRunner()


def cli(*args):
    return runner.invoke(app, [str(a) for a in args])


def plane_channels(depth: float, coverage: np.ndarray, albedo=(0.5, 0.4, 0.3)) -> dict:
    h, w = coverage.shape
    out = {"Z": np.where(coverage > 0, depth, 0.0), "coverage": coverage.astype(np.float64)}
    out.update({f"N.{c}": np.where(coverage > 0, v, 0.0) for c, v in zip("XYZ", (0.0, 0.0, 1.0), strict=True)})
    out.update({f"albedo.{c}": np.where(coverage > 0, v, 0.0) for c, v in zip("RGB", albedo, strict=True)})
    out["roughness"] = np.full((h, w), 0.5)
    out["instance"] = np.where(coverage > 0, 0, 0xFFFFFFFF).astype(np.uint32)
    for key in list(out):
        if key not in ("instance",):
            out[f"var.{key}"] = np.zeros((h, w))
    return out


def test_geometry_scores_count_holes_extras_and_depth_in_voxels():
    cover = np.zeros((20, 30))
    cover[5:15, 5:25] = 1.0
    cover[5:15, 4] = 0.5  # an edge column: neither hole nor extra
    reference = plane_channels(2.0, cover)
    run_cover = (cover >= 1).astype(float)
    run_cover[6, 6] = 0  # one hole
    run_cover[0, 0:4] = 1  # four extra pixels
    run = plane_channels(2.0 + 0.01, run_cover)
    s = score_run(run, reference, instance_voxel=[0.02])
    assert s["holes"] == pytest.approx(1 / 200)
    assert s["extra"] == pytest.approx(4 / run_cover.sum())
    assert s["depth_voxels"]["mean"] == pytest.approx(0.5) and s["depth_signed_mean_voxels"] == pytest.approx(0.5)
    assert s["normal_degrees"]["max"] == pytest.approx(0.0, abs=1e-6) and s["albedo_abs"]["max"] == pytest.approx(0)
    runs = [plane_channels(2.0 + d, cover >= 1) for d in (0.0, 0.02)]
    g = score_geometry(runs, reference, [0.02])
    assert g["mean"]["depth_voxels"]["mean"] == pytest.approx(0.5)
    depth = decompositions(runs, reference)["depth"]
    assert depth.noise == pytest.approx(0.02**2 / 2) and depth.bias2 == pytest.approx(0.01**2 - 0.02**2 / 4)


def test_geometry_scores_measure_tilted_normals_and_shifted_albedo():
    cover = np.zeros((12, 16))
    cover[2:10, 3:13] = 1.0
    reference = plane_channels(2.0, cover, albedo=(0.5, 0.4, 0.3))
    run = plane_channels(2.0, cover, albedo=(0.55, 0.4, 0.3))
    tilt = np.radians(10.0)
    run["N.X"], run["N.Z"] = np.where(cover > 0, np.sin(tilt), 0.0), np.where(cover > 0, np.cos(tilt), 0.0)
    s = score_run(run, reference, instance_voxel=[0.01])
    assert s["normal_degrees"]["mean"] == pytest.approx(10.0, abs=1e-6)
    assert s["albedo_abs"]["max"] == pytest.approx(0.05, abs=1e-9) and s["albedo_abs"]["count"] == 80
    from comparisons.metrics import delta_e2000_lab, srgb_to_lab
    from shared_scene.imageio import linear_to_srgb

    expected = delta_e2000_lab(*(srgb_to_lab(linear_to_srgb(np.array(c))) for c in ((0.55, 0.4, 0.3), (0.5, 0.4, 0.3))))
    assert s["albedo_delta_e2000"]["mean"] == pytest.approx(float(expected), rel=1e-9) and expected > 1.0


@pytest.fixture(scope="module")
def scored(tmp_path_factory):
    out = tmp_path_factory.mktemp("score")
    reference = ReferenceSettings(spp=4, seeds=2, mesh_factor=1.0, scale=0.25)
    report = pipeline.score_scene(builtin.get("tiny"), Job(out), ScoreJob(reference=reference, runs=2))
    return out, report


@pytest.mark.slow
def test_score_scene_scores_geometry_and_sweeps_the_splatter(scored):
    out, report = scored
    scores = json.loads((out / "scores.json").read_text())
    assert scores["format"] == "claybench-scores" and scores["version"] == 1 and scores["lighting"] is True
    lights = len(builtin.get("tiny").lights)
    stages = {"radiance", "direct.environment", "indirect"} | {f"direct.light_{i}" for i in range(lights)}
    assert set(scores["radiance"]) == stages
    direct = scores["radiance"]["direct.light_0"]
    assert direct["pixels"] > 0 and direct["rel_mse"] >= 0 and {"bias2", "noise"} <= set(direct["decomposition"])
    g = scores["geometry"]
    assert g["runs"] == 2 and len(g["per_run"]) == 2
    assert 0 <= g["mean"]["holes"] < 0.02 and g["mean"]["depth_voxels"]["median"] < 2.0
    assert set(g["decomposition"]) == {"coverage", "depth", "albedo"}
    assert {"mse", "rel_mse", "rel_mse_epsilon", "smape", "smape_epsilon", "psnr", "flip_ldr", "delta_e2000"} <= set(
        scores["albedo_image"]
    )
    assert set(scores["sweeps"]) == {"lod_bias", "keep", "jitter", "ao_rays", "ao_trace"}
    assert scores["ao"]["pixels"] > 0 and scores["ao"]["decomposition"]["runs"] == 2
    lod = scores["sweeps"]["lod_bias"]
    assert [r["value"] for r in lod] == sorted(r["value"] for r in lod)
    assert lod[-1]["splats"] < lod[0]["splats"]  # coarser levels draw fewer splats
    assert (out / "errors.exr").is_file() and report.stat().st_size > 10_000


@pytest.mark.slow
def test_score_command_caches_the_reference(tmp_path):
    args = ("score", "tiny", "--runs", 2, "--spp", 2, "--seeds", 2, "--scale", 0.25, "--mesh-factor", 1, "--no-sweep")
    first = cli(*args, "--out", tmp_path / "first")
    assert first.exit_code == 0, first.output
    second = cli(*args, "--out", tmp_path / "again")
    assert second.exit_code == 0, second.output
    assert "cached reference" in second.output and "report.html" in second.output
    before = {p: p.read_bytes() for p in (tmp_path / "again").rglob("*") if p.is_file()}
    assert cli(*args, "--out", tmp_path / "again").exit_code == 2  # no silent overwrite, no byte changed
    assert {p: p.read_bytes() for p in (tmp_path / "again").rglob("*") if p.is_file()} == before
    replaced = cli(*args, "--runs", 3, "--out", tmp_path / "again", "--overwrite")
    assert replaced.exit_code == 0, replaced.output
    assert json.loads((tmp_path / "again" / "scores.json").read_text())["geometry"]["runs"] == 3


@pytest.mark.slow
def test_compare_reads_the_folders_and_refuses_mismatches(tmp_path):
    gt = cli("gt", "tiny", "--spp", 2, "--seeds", 2, "--scale", 0.25, "--mesh-factor", 1, "--out", tmp_path / "gt")
    assert gt.exit_code == 0, gt.output
    assert cli("frame", "tiny", "--out", tmp_path / "full").exit_code == 0
    r = cli("compare", tmp_path / "full", tmp_path / "gt", "--out", tmp_path / "cmp")
    assert r.exit_code == 2 and "resolution" in r.output  # 640x360 against 160x90
    r = cli("compare", tmp_path / "nowhere", tmp_path / "gt", "--out", tmp_path / "cmp")
    assert r.exit_code == 2 and "frame.json" in r.output
    assert cli("frame", "instances", "--out", tmp_path / "other", "--scale", 0.25).exit_code == 0  # also 160x90
    r = cli("compare", tmp_path / "other", tmp_path / "gt", "--out", tmp_path / "cmp")
    assert r.exit_code == 2 and "different scenes" in r.output and str(tmp_path / "other") in r.output
    assert cli("frame", "tiny", "--out", tmp_path / "rt", "--runs", 2, "--scale", 0.25).exit_code == 0
    r = cli("compare", tmp_path / "rt", tmp_path / "gt", "--out", tmp_path / "cmp")
    assert r.exit_code == 0, r.output
    scores = json.loads((tmp_path / "cmp" / "scores.json").read_text())
    assert scores["geometry"]["runs"] == 2 and scores["sweeps"] == {}
    assert all((tmp_path / "cmp" / f"error_{n}.png").is_file() for n in ("depth", "normal", "albedo", "coverage"))
    before = {p.name: p.read_bytes() for p in (tmp_path / "cmp").iterdir()}
    assert cli("compare", tmp_path / "rt", tmp_path / "gt", "--out", tmp_path / "cmp").exit_code == 2
    assert {p.name: p.read_bytes() for p in (tmp_path / "cmp").iterdir()} == before
    r = cli("compare", tmp_path / "rt", tmp_path / "gt", "--out", tmp_path / "crop", "--crop", "10,60,20,140")
    assert r.exit_code == 0, r.output
    cropped = json.loads((tmp_path / "crop" / "scores.json").read_text())
    assert cropped["crop"] == [10, 60, 20, 140] and cropped["albedo_image"]["pixels"] <= 50 * 120
    assert cli("frame", "tiny", "--out", tmp_path / "one", "--scale", 0.25).exit_code == 0
    r = cli("compare", tmp_path / "one", tmp_path / "gt", "--out", tmp_path / "cmp_one")
    assert r.exit_code == 0, r.output
    single = json.loads((tmp_path / "cmp_one" / "scores.json").read_text())
    assert single["geometry"]["runs"] == 1 and "decomposition" not in single["geometry"]
    for bad in ("1,2,3", "10,5,0,10", "0,10,0,999"):
        r = cli("compare", tmp_path / "rt", tmp_path / "gt", "--out", tmp_path / "bad", "--crop", bad)
        assert r.exit_code == 2 and "crop" in r.output and not (tmp_path / "bad").exists()


def test_report_renders_in_headless_chromium(scored, tmp_path):
    out, _ = scored
    assert_healthy(out / "report.html", images=8)  # every inlined image decoded, no script error
    _, dom, _ = page_health(out / "report.html")
    page = (out / "report.html").resolve().as_uri()
    shot = tmp_path / "report.png"
    run = subprocess.run(
        [chromium(), *FLAGS, "--window-size=1400,2200", f"--screenshot={shot}", page],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert run.returncode == 0 and shot.is_file(), run.stderr[-2000:]
    pixels = np.asarray(Image.open(shot).convert("RGB"), dtype=np.float64)
    assert pixels.shape[:2] == (2200, 1400) and pixels.std() > 20  # not a blank page
    check_report_content(dom, json.loads((out / "scores.json").read_text()))


class Tables(HTMLParser):
    """Every table of a page as rows of cell texts, and every canvas's attributes."""

    def __init__(self):
        super().__init__()
        self.tables, self.canvases, self.cell = [], [], None

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self.cell = ""
        elif tag == "canvas":
            self.canvases.append(dict(attrs))

    def handle_data(self, data):
        if self.cell is not None:
            self.cell += data

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self.cell is not None:
            self.tables[-1][-1].append(self.cell)
            self.cell = None


def check_report_content(dom: str, scores: dict) -> None:
    """The page's tables say what scores.json says, its notes are there, and each canvas drew its linear image
    through sRGB (decoded here with numpy, independently of the page's script)."""
    page = Tables()
    page.feed(dom)
    rows = {row[0]: row for table in page.tables for row in table if row}
    g = scores["geometry"]["mean"]
    assert rows["holes (covered reference pixels left empty)"][1] == f"{100 * g['holes']:.4g}"
    assert rows["normal error"][1] == f"{g['normal_degrees']['mean']:.4g}"
    assert rows["albedo ΔE2000"][2] == f"{g['albedo_delta_e2000']['median']:.4g}"
    mse = {row[0]: row[1] for table in page.tables for row in table if row and row[0] in ("coverage", "depth")}
    assert mse["depth"] == f"{scores['geometry']['decomposition']['depth']['mse_measured']:.4g}"
    albedo = next(table for table in page.tables if table[0][0] == "pixels")
    assert (
        albedo[1][0] == f"{scores['albedo_image']['pixels']:,}"
        and albedo[1][6] == f"{scores['albedo_image']['psnr']:.2f}"
    )
    assert html.escape(scores["note"], quote=False) in dom and "Across the runs: bias²" in dom
    for light, s in scores["shadows"].items():
        assert rows[light][2] == f"{100 * s['disagree']:.2f}" and rows[light][3] == f"{100 * s['leak']:.2f}"
    exposed = [c for c in page.canvases if "data-linear" in c]  # the viewer's canvas is checked by its own test
    assert exposed
    for canvas in exposed:
        w, h = int(canvas["data-width"]), int(canvas["data-height"])
        linear = np.frombuffer(base64.b64decode(canvas["data-linear"]), "<f2").astype(np.float64).reshape(h, w, 3)
        drawn = Image.open(io.BytesIO(base64.b64decode(canvas["data-drawn"].split(",", 1)[1])))
        drawn = np.asarray(drawn.convert("RGB"), dtype=np.float64)
        expected = np.round(255 * linear_to_srgb(linear))
        assert drawn.std() > 0 and np.abs(drawn - expected).max() <= 1.0


def viewer_images(dom: str) -> list[tuple[str, np.ndarray]]:
    """The viewer's images as the page embeds them, decoded here with numpy."""
    data = json.loads(re.search(r"<script type='application/json' id='viewer-data'>(.*?)</script>", dom, re.S)[1])
    return [
        (
            v["name"],
            np.frombuffer(base64.b64decode(v["data"]), "<f2").astype(np.float64).reshape(v["height"], v["width"], 3),
        )
        for v in data
    ]


def test_report_viewer_zooms_flips_and_exposes_in_chromium(scored):
    """Playwright drives the report's viewer in Chromium as a person would: keys flip realtime and reference and
    show the error, the wheel zooms about the cursor (the pixel under it stays), ] raises the exposure. Each
    time the drawn canvas pixel is the embedded linear value through 2^EV and sRGB (decoded here with numpy), the
    readout names the pixel under the cursor, and the console stays free of errors."""
    sync_playwright = playwright()
    out, _ = scored
    dom = (out / "report.html").read_text()
    images = viewer_images(dom)
    names = [n for n, _ in images]
    assert names[:2] == ["realtime radiance", "reference radiance"] and names[-1].startswith("|realtime")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium(), args=["--no-sandbox", "--disable-gpu"])
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        problems = []
        page.on("pageerror", lambda e: problems.append(str(e)))
        page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
        page.goto((out / "report.html").resolve().as_uri())
        page.wait_for_function("document.body.dataset.ready === '1'")
        canvas = page.locator("#view")
        canvas.scroll_into_view_if_needed()
        box = canvas.bounding_box()
        width = int(page.evaluate("document.getElementById('view').width"))
        css = box["width"] / width  # CSS pixels per canvas pixel

        def drawn(cx: int, cy: int) -> np.ndarray:
            js = f"Array.from(document.getElementById('view').getContext('2d').getImageData({cx}, {cy}, 1, 1).data)"
            return np.array(page.evaluate(js)[:3], dtype=np.float64)

        def expected(index: int, cx: int, cy: int, zoom: float, x0: float, y0: float, ev: float) -> np.ndarray:
            im = images[index][1]
            ix, iy = int(np.floor((cx + 0.5 - x0) / zoom)), int(np.floor((cy + 0.5 - y0) / zoom))
            return np.round(255 * np.minimum(1.0, linear_to_srgb(im[iy, ix] * 2.0**ev)))

        def state():
            return page.evaluate("({...document.body.dataset})")

        h, w = images[0][1].shape[:2]
        fit = width / w
        cx, cy = width // 3, int(h * fit) // 2
        assert state()["viewerImage"] == "realtime radiance" and float(state()["viewerZoom"]) == 1.0
        assert np.abs(drawn(cx, cy) - expected(0, cx, cy, fit, 0, 0, 0)).max() <= 1
        page.keyboard.press("2")
        assert state()["viewerImage"] == "reference radiance"
        assert np.abs(drawn(cx, cy) - expected(1, cx, cy, fit, 0, 0, 0)).max() <= 1
        page.keyboard.press("f")
        assert state()["viewerImage"] == "realtime radiance"
        page.mouse.move(box["x"] + (cx + 0.5) * css, box["y"] + (cy + 0.5) * css)
        before = state()["readout"]
        assert before.startswith("realtime radiance  (")
        page.mouse.wheel(0, -120)
        page.wait_for_function("document.body.dataset.viewerZoom === '2'")
        page.mouse.move(box["x"] + (cx + 0.5) * css + 0.1, box["y"] + (cy + 0.5) * css)
        assert state()["readout"] == before  # zoomed about the cursor: the same pixel under it
        x0, y0 = cx + 0.5 - 2 * (cx + 0.5), cy + 0.5 - 2 * (cy + 0.5)  # the view's origin after zooming ×2 there
        assert np.abs(drawn(cx, cy) - expected(0, cx, cy, 2 * fit, x0, y0, 0)).max() <= 1
        page.keyboard.press("]")
        page.keyboard.press("]")
        assert state()["viewerEv"] == "1"
        assert np.abs(drawn(cx, cy) - expected(0, cx, cy, 2 * fit, x0, y0, 1.0)).max() <= 1
        page.keyboard.press("e")
        assert state()["viewerImage"] == names[-1]
        browser.close()
    assert not problems, problems


# The modelled reference and the verdicts on synthetic frames: planes built here, nothing rendered.
LIGHTS = ("direct.light_0", "direct.light_1", "direct.environment", "fog")  # the reference's one-bounce stages
SEEDS = 8


def rgb(image: np.ndarray, prefix: str = "") -> dict:
    return {f"{prefix}{c}": np.ascontiguousarray(image[..., i], dtype=np.float32) for i, c in enumerate("RGB")}


def synthetic_reference(seed: int = 0) -> tuple[dict, dict]:
    """Reference planes over a covered 20 × 30 square of a 24 × 32 image: each stage of :data:`LIGHTS` a random
    image with its variance, and the radiance their sum plus 0.1 of light no stage holds (the higher bounces)."""
    from shared_scene.imageio import stage_prefix

    r = np.random.default_rng(seed)
    cover = np.zeros((24, 32))
    cover[2:22, 1:31] = 1.0
    planes = plane_channels(2.0, cover)
    stages = {name: r.uniform(0.05, 0.3, (24, 32, 3)) for name in LIGHTS}
    variances = {name: r.uniform(1e-6, 1e-4, (24, 32, 3)) for name in LIGHTS}
    for name in LIGHTS:
        planes.update(rgb(stages[name], stage_prefix(name)) | rgb(variances[name], f"{stage_prefix(name)}var."))
    planes.update(rgb(sum(stages.values()) + 0.1) | rgb(np.full((24, 32, 3), 2e-4), "var."))
    planes.update({"AO": np.full((24, 32), 0.7), "var.AO": np.full((24, 32), 1e-4)})
    return planes, {"coverage": cover}


def synthetic_runs(reference: dict, layers: tuple[str, ...], runs: int, seed: int = 1, extra: str | None = None):
    """``runs`` runs' planes carrying ``layers`` (each the reference stage + noise 0.01; ``extra``, a layer the
    reference lacks, 0.05 everywhere), their radiance the sum of them."""
    from shared_scene.imageio import stage_image, stage_prefix

    r = np.random.default_rng(seed)
    out = []
    for _ in range(runs):
        planes = plane_channels(2.0, reference["coverage"] >= 1)
        images = {name: stage_image(reference, name) + r.normal(0, 0.01, (24, 32, 3)) for name in layers}
        if extra is not None:
            images[extra] = np.full((24, 32, 3), 0.05)
        for name, image in images.items():
            planes.update(rgb(image, stage_prefix(name)))
        planes.update(rgb(sum(images.values())))
        planes["AO"] = np.full((24, 32), 0.7, dtype=np.float32) + r.normal(0, 0.01, (24, 32)).astype(np.float32)
        out.append({k: v for k, v in planes.items() if not k.startswith("var.")})
    return out


def test_the_modelled_reference_is_the_sum_of_the_stages_the_frame_carries():
    """A frame carrying ``direct.light_0``, ``direct.environment`` and an ``indirect`` layer the reference has no stage
    of: the modelled reference sums those two stages, plane by plane (summed here from the planes), names
    ``indirect`` as unmatched, bounds its variance by (σ₀ + σ_env)², and leaves out the rest of the full radiance,
    whose share is Σ (R − M) / Σ R over the covered pixels, channel by channel here."""
    from comparisons.modelled import light_layers, modelled_reference, unmodelled_share
    from shared_scene.imageio import stage_names

    reference, _ = synthetic_reference()
    (run,) = synthetic_runs(reference, ("direct.light_0", "direct.environment"), 1, extra="indirect")
    assert light_layers(stage_names(run)) == ["direct.light_0", "direct.environment", "indirect"]
    m = modelled_reference(light_layers(stage_names(run)), reference)
    assert m.stages == ("direct.environment", "direct.light_0") and m.unmatched == ("indirect",)
    for i, c in enumerate("RGB"):
        summed = reference[f"direct.light_0.{c}"].astype(np.float64) + reference[f"direct.environment.{c}"]
        np.testing.assert_allclose(m.mean[..., i], summed, rtol=1e-15)
        sd = np.sqrt(reference[f"direct.light_0.var.{c}"].astype(np.float64))
        sd = sd + np.sqrt(reference[f"direct.environment.var.{c}"].astype(np.float64))
        np.testing.assert_allclose(m.variance[..., i], sd**2, rtol=1e-12)
    alone = modelled_reference(["direct.light_1"], reference)
    assert np.array_equal(alone.variance[..., 0], reference["direct.light_1.var.R"])  # one stage: its own, exactly
    covered = reference["coverage"] >= 1
    full = sum(reference[c].astype(np.float64)[covered].sum() for c in "RGB")
    kept = sum(m.mean[..., i][covered].sum() for i in range(3))
    assert unmodelled_share(np.stack([reference[c] for c in "RGB"], -1), m.mean, covered) == pytest.approx(
        100 * (full - kept) / full, rel=1e-12
    )


def test_a_frame_carrying_one_light_layer_scores_its_radiance_against_the_modelled_reference_as_that_stage():
    """Every stage off but one: the frame's radiance is its ``direct.light_1``, and its scores against the modelled
    reference (the metrics of run 0, the decomposition over the runs, the verdict) are that stage's own, while
    against the full reference (three more stages and the bounces) they are not."""
    from comparisons.radiance import score_modelled, score_radiance

    reference, _ = synthetic_reference()
    runs = synthetic_runs(reference, ("direct.light_1",), 3)
    stages = score_radiance(runs, reference, SEEDS)
    modelled = score_modelled(runs, reference, SEEDS)
    assert modelled["stages"] == ["direct.light_1"] and modelled["unmatched"] == []
    assert modelled["radiance"] == stages["direct.light_1"]
    assert stages["direct.light_1"]["verdict"]["within_noise"] is True  # reference + noise, both stated
    assert stages["radiance"]["verdict"]["within_noise"] is False  # the full radiance holds what the frame lacks
    assert stages["radiance"]["rel_mse"] > 50 * modelled["radiance"]["rel_mse"]


def synthetic_frames(reference: dict, layers: tuple[str, ...], runs: int, extra: str | None = None):
    """:class:`Frames` and a :class:`ReferenceSet` of the synthetic planes, as ``compare`` reads them from folders."""
    from offline.reference import ReferenceSet
    from realtime.frames import Frames
    from realtime.gbuffer import GBuffer
    from realtime.io import light_layers

    identity = {"scene": "synthetic", "camera": "synthetic", "time": 0.0, "moving": False}
    settings = ReferenceSettings(spp=4, seeds=SEEDS)
    meta = {**settings.as_dict(), "scene": "synthetic", "resolution": [32, 24], "identity": identity}
    ref = ReferenceSet.from_channels(reference, meta, "the synthetic reference")
    planes = synthetic_runs(reference, layers, runs, extra=extra)
    for p in planes:
        p.update(point=p["instance"])
    frame_meta = {
        "runs": runs, "resolution": [32, 24], "frame": 0, "seeds": list(range(runs)), "instance_voxel": [0.01],
        "settings": {"ao_distance": settings.ao_distance}, "identity": identity,
    }  # fmt: skip
    frames = Frames([GBuffer.from_channels(p) for p in planes], frame_meta, layers=[light_layers(p) for p in planes])
    return frames, ref


def test_scores_json_the_table_and_the_report_carry_the_modelled_radiance_and_every_verdict(tmp_path):
    """Through ``score`` and its writers: scores.json's ``modelled`` section (its stages, what is unmatched, the
    unmodelled share) and a verdict under every stage and the AO; the command line's table and the report's hold the
    modelled row beside the radiance with the same figures, and say what the modelled reference leaves out."""
    from rich.console import Console

    from claybench.console import modelled_line, radiance_table
    from comparisons import score
    from comparisons.io import write_scores

    reference, _ = synthetic_reference()
    frames, ref = synthetic_frames(reference, ("direct.light_0", "fog"), 3, extra="indirect")
    scores = score(frames, ref)
    write_scores(scores, tmp_path)
    doc = json.loads((tmp_path / "scores.json").read_text())
    m = doc["modelled"]
    assert m["stages"] == ["direct.light_0", "fog"] and m["unmatched"] == ["indirect"]  # by name
    assert 0 < m["unmodelled_share"] < 100 and m["radiance"]["verdict"]["runs"] == 3
    for stage in ("radiance", "direct.light_0", "fog"):
        v = doc["radiance"][stage]["verdict"]
        assert isinstance(v["within_noise"], bool) and 0 <= v["passing_fraction"] <= 1 and v["alpha"] == 0.01
        assert v["threshold"] == pytest.approx(1 - 0.99 ** (1 / v["tests"]))
    assert doc["radiance"]["fog"]["verdict"]["within_noise"] is True and doc["ao"]["verdict"]["tests"] == 20 * 30
    printed = Console(width=250, record=True)
    printed.print(radiance_table(scores))
    text = printed.export_text()
    row = next(line for line in text.splitlines() if "radiance (modelled)" in line)
    passing = 100 * m["radiance"]["verdict"]["passing_fraction"]
    assert f"{m['radiance']['rel_mse']:.3g}" in row and f"{passing:.2f}" in row
    assert f"{m['unmodelled_share']:.1f} %" in modelled_line(scores) and "indirect" in modelled_line(scores)
    page = Tables()
    page.feed((tmp_path / "report.html").read_text())
    rows = {row[0]: row for t in page.tables for row in t if row}
    assert rows["radiance (modelled)"][1] == f"{m['radiance']['rel_mse']:.4g}"
    fog = doc["radiance"]["fog"]["verdict"]
    assert rows["fog"][-1] == "within noise" and rows["fog"][-3] == f"{100 * fog['passing_fraction']:.2f}"
    assert f"{m['unmodelled_share']:.1f} %" in (tmp_path / "report.html").read_text()
    one, _ = synthetic_frames(reference, ("direct.light_0",), 1)
    single = score(one, ref).to_json()
    assert single["radiance"]["radiance"]["verdict"]["within_noise"] is None
    assert "2 realtime runs" in single["modelled"]["radiance"]["verdict"]["reason"]

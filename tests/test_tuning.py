"""Tuning (tuning/, claybench tune): the space as data, a search that finds a known optimum, resuming, the executors
agreeing, the settings file, and a scheduler that is not there."""

from __future__ import annotations

import json

import numpy as np
import pytest
from browser import assert_healthy

from offline import ReferenceSettings
from realtime import FrameSettings
from shared_scene import builtin
from shared_scene.errors import ClaybenchError
from shared_scene.executors import DaskExecutor, LocalExecutor
from tuning.objective import Problem
from tuning.search import open_study, run_trial, tune
from tuning.space import Parameter, SearchSpace, read_space

TRUTH = ReferenceSettings(spp=4, seeds=2, mesh_factor=0.5, scale=0.1)  # tiny at 64×36
FRAMES, WARMUP = 6, 2


@pytest.fixture(scope="module")
def problem() -> Problem:
    """tiny's static sequence at 64×36 against its ground truth (one render: it does not move)."""
    from claybench.jobs import Job, TruthJob
    from claybench.pipeline import frame_references

    scene = builtin.get("tiny")
    truth = frame_references(scene, Job(source="tiny"), TruthJob(TRUTH), FRAMES, FrameSettings().frame_dt)
    return Problem.of(scene.scaled(TRUTH.scale), truth, WARMUP, runs=2)


# The optimum by construction: TAA lowers the noise, and the finest LOD the bias; the base settings are the worst.
TOY = SearchSpace(
    (Parameter("taa", "choice", choices=("off", "geometric")), Parameter("lod_bias", "choice", choices=(0.0, 3.0))),
    FrameSettings(taa="off", lod_bias=3.0, ao_distance=TRUTH.ao_distance),
)


def test_the_space_is_read_from_toml_and_json_and_bad_fields_are_named(tmp_path):
    toml = tmp_path / "space.toml"
    toml.write_text('[parameters.taa_alpha]\nkind = "float"\nlow = 0.05\nhigh = 0.3\nlog = true\n'
                    '[parameters.ao_rays]\nkind = "choice"\nchoices = [1, 2, 4]\n')  # fmt: skip
    space = read_space(toml)
    assert [p.name for p in space.parameters] == ["taa_alpha", "ao_rays"]
    assert np.allclose(space.parameters[0].grid(3), [0.05, np.sqrt(0.05 * 0.3), 0.3])
    assert len(space.grid(3)) == 9 and read_space(_as_json(tmp_path, space)).as_dict() == space.as_dict()
    bad = tmp_path / "bad.json"
    for body, field in (
        ({"parameters": {"ao_rays": {"kind": "choice", "choices": [1, 3]}}}, "parameters.ao_rays"),
        ({"parameters": {"no_such": {"kind": "float", "low": 0, "high": 1}}}, "parameters.no_such"),
        ({"parameters": {"taa_alpha": {"kind": "float", "low": 0.5, "high": 0.1}}}, "parameters.taa_alpha"),
        ({"parameters": {"taa_alpha": {"kind": "float", "low": 0.1, "high": 0.5, "width": 2}}}, "taa_alpha.width"),
    ):
        bad.write_text(json.dumps(body))
        with pytest.raises(ClaybenchError, match=f"{bad}: .*{field}"):
            read_space(bad)


def _as_json(tmp_path, space: SearchSpace):
    path = tmp_path / "space.json"
    path.write_text(json.dumps(space.as_dict()))
    return path


def test_a_grid_finds_the_known_optimum_and_nsga2_reaches_it(problem, tmp_path):
    """Every grid point, and 8 seeded NSGA-II trials, over a space whose best point is known (TOY): both recommend
    it with an unlimited budget, and NSGA-II's relMSE equals the grid's."""
    grid = tune(problem, TOY, 0, tmp_path / "grid", LocalExecutor(), budget_ms=1e9, sampler="grid")
    assert len(grid.trials) == 5 and grid.baseline.values == {"taa": "off", "lod_bias": 3.0}
    assert grid.recommended.values == {"taa": "geometric", "lod_bias": 0.0}
    errors = {json.dumps(r.values, sort_keys=True): r.metrics["relmse"] for r in grid.trials}
    assert min(errors.values()) < 0.8 * sorted(set(errors.values()))[1]  # a clear optimum
    search = tune(problem, TOY, 8, tmp_path / "nsga2", LocalExecutor(), budget_ms=1e9, sampler="nsga2", seed=1)
    assert search.recommended.metrics["relmse"] == grid.recommended.metrics["relmse"]  # same settings, same bits
    nothing = tune(problem, TOY, 0, tmp_path / "grid", LocalExecutor(), budget_ms=0.0, sampler="grid")
    assert nothing.recommended is None  # no trial fits a budget of 0 ms
    best = open_study(tmp_path / "nsga2", TOY).best_trials  # one host: the front is Optuna's, each setting once
    (front,) = search.pareto.values()
    assert {r.number for r in front} <= {t.number for t in best}
    assert {json.dumps(r.values, sort_keys=True) for r in front} == {json.dumps(t.params, sort_keys=True) for t in best}


def _fake(job) -> dict:
    """A trial's metrics in closed form, for the search machinery alone: relMSE against the modelled reference
    (α − 0.2)² + 0.01 / rays, against the full one (α − 0.3)² + 0.01 / rays (an α too high compensating for the
    light the frame leaves out)."""
    _, settings = job
    rays = 0.01 / settings.ao_rays
    metrics = dict.fromkeys(("flip", "bias2", "bias2_modelled", "noise", "ghosting", "flicker"), 0.0)
    alpha = settings.taa_alpha
    errors = {"relmse_modelled": (alpha - 0.2) ** 2 + rays, "relmse": (alpha - 0.3) ** 2 + rays}
    return {**metrics, **errors, "ms": 1.0 + settings.ao_rays, "host": "test"}


def fake_problem() -> Problem:
    """A problem whose trials are :func:`_fake`'s: nothing is rendered."""
    from comparisons.modelled import ModelledReference

    scene = builtin.get("tiny").scaled(0.05)
    w, h = scene.camera.resolution
    zeros = np.zeros((2, h, w, 3))
    return Problem(scene, zeros, zeros, ModelledReference((), (), zeros, zeros), 2, 1)


FAKE_SPACE = SearchSpace(
    (Parameter("taa_alpha", "float", 0.05, 0.5), Parameter("ao_rays", "choice", choices=(1, 2, 4)))
)


def test_an_interrupted_tune_resumes_without_rerunning_its_trials(tmp_path):
    """A tune stopped by an interrupt at its fourth evaluation continues from the three it completed; asking for more
    trials later runs only the new ones."""
    calls = []

    def stops_at_the_fourth(job):
        if len(calls) == 3:
            raise KeyboardInterrupt
        calls.append(job[1])
        return _fake(job)

    problem = fake_problem()
    with pytest.raises(KeyboardInterrupt):
        tune(problem, FAKE_SPACE, 6, tmp_path, LocalExecutor(), 10.0, run=stops_at_the_fourth)
    resumed = []
    result = tune(
        problem, FAKE_SPACE, 6, tmp_path, LocalExecutor(), 10.0, run=lambda job: resumed.append(1) or _fake(job)
    )
    assert len(result.trials) == 6 and len(calls) == 3 and len(resumed) <= 3
    more = tune(
        problem, FAKE_SPACE, 8, tmp_path, LocalExecutor(), 10.0, run=lambda job: resumed.append(1) or _fake(job)
    )
    assert len(more.trials) == 8 and len(resumed) <= 5
    assert [r.number for r in more.trials][:6] == [r.number for r in result.trials]


def test_each_objective_recommends_its_own_optimum_from_the_same_trials(tmp_path):
    """Every grid point of α ∈ {0.1, 0.2, 0.3} × rays ∈ {1, 4}: the modelled objective recommends α = 0.2, the
    radiance objective α = 0.3 (each :func:`_fake`'s optimum), ranking the front by its own error; the second tune in
    the same folder renders nothing (every trial keeps both errors) and keeps a study of its own. ``pareto.json`` and
    ``recommended.json`` say which objective; a cached result without the modelled error is measured again."""
    from tuning.report import write_outputs

    space = SearchSpace(
        (Parameter("taa_alpha", "choice", choices=(0.1, 0.2, 0.3)), Parameter("ao_rays", "choice", choices=(1, 4)))
    )
    calls = []

    def counted(job):
        calls.append(job[1])
        return _fake(job)

    problem = fake_problem()
    modelled = tune(problem, space, 0, tmp_path, LocalExecutor(), 10.0, sampler="grid", run=counted)
    assert modelled.objective == "modelled" and modelled.recommended.values == {"taa_alpha": 0.2, "ao_rays": 4}
    rendered = len(calls)
    full = tune(problem, space, 0, tmp_path, LocalExecutor(), 10.0, sampler="grid", run=counted, objective="radiance")
    assert full.recommended.values == {"taa_alpha": 0.3, "ao_rays": 4} and len(calls) == rendered
    assert len(full.trials) == len(modelled.trials) == 7  # six points and the base settings, each study its own
    (front,) = full.pareto.values()
    assert [r.metrics["relmse"] for r in front] == sorted(r.metrics["relmse"] for r in front)
    write_outputs(full, tmp_path / "out")
    recorded = json.loads((tmp_path / "out" / "recommended.json").read_text())
    assert recorded["objective"] == "radiance" and recorded["trial"]["metrics"]["relmse_modelled"] > 0
    assert FrameSettings.read(tmp_path / "out" / "recommended.json").taa_alpha == 0.3
    assert json.loads((tmp_path / "out" / "pareto.json").read_text())["objective"] == "radiance"
    again = tmp_path / "again"
    tune(problem, space, 0, again, LocalExecutor(), 10.0, sampler="grid", run=counted)
    entry = next((again / "trials").iterdir())
    entry.write_text(json.dumps({k: v for k, v in json.loads(entry.read_text()).items() if k != "relmse_modelled"}))
    before = len(calls)
    tune(problem, space, 0, again, LocalExecutor(), 10.0, sampler="grid", run=counted, objective="radiance")
    assert len(calls) == before + 1  # the entry without the modelled error, and only it


@pytest.mark.slow
def test_a_local_dask_cluster_of_two_workers_gives_the_local_executors_trials(problem, tmp_path):
    """The same seeded search on a LocalCluster of 2 worker processes and in this process: the same settings tried
    and the same errors, bit for bit, so the same Pareto wherever the times order the trials alike (each worker
    renders and times its own trials, and times differ between runs)."""
    local = tune(problem, TOY, 5, tmp_path / "local", LocalExecutor(), 1e9, seed=3)
    cluster = DaskExecutor("local", local_workers=2)
    try:
        assert cluster.workers == 2
        remote = tune(problem, TOY, 5, tmp_path / "dask", cluster, 1e9, seed=3, run=run_trial)
    finally:
        cluster.close()

    def errors(result):
        return sorted(
            (json.dumps(r.values, sort_keys=True), r.metrics["relmse"], r.metrics["flip"]) for r in result.trials
        )

    assert len(remote.trials) == 5 and errors(local) == errors(remote)
    assert (
        min(local.trials, key=lambda r: r.metrics["relmse"]).values
        == min(remote.trials, key=lambda r: r.metrics["relmse"]).values
    )  # the front's low-error end, where the times do not decide


def test_tune_writes_its_outputs_and_the_recommendation_drives_frame(tmp_path, monkeypatch):
    """``claybench tune`` on TOY's space: pareto.json, recommended.json and the report; ``frame --settings`` takes the
    recommendation; a scheduler that is not there is exit code 2 within the connection timeout (made 1 s here), not
    a hang."""
    from typer.testing import CliRunner

    from claybench.cli import app

    space = _as_json(tmp_path, TOY)
    out = tmp_path / "tune"
    args = ["tune", "tiny", "--budget-ms", "1e6", "--space", space, "--sampler", "grid", "--frames", FRAMES]
    args += ["--warmup", WARMUP, "--spp", 4, "--seeds", 2, "--mesh-factor", 0.5, "--scale", 0.1, "--out", out]
    r = CliRunner().invoke(app, [str(a) for a in args])
    assert r.exit_code == 0, r.output
    pareto = json.loads((out / "pareto.json").read_text())
    assert len(pareto["trials"]) == 5 and pareto["recommended"] is not None
    printed = r.output.replace("\n", " ")
    assert "Pareto front on" in printed and "defaults (trial 0): relMSE" in printed
    assert f"recommended (trial {pareto['recommended']}): relMSE" in printed
    recommended = FrameSettings.read(out / "recommended.json")
    assert recommended.taa == "geometric" and recommended.lod_bias == 0.0
    assert "Pareto" in (out / "tune_report.html").read_text()
    assert_healthy(out / "tune_report.html", images=3)
    frame = CliRunner().invoke(app, ["frame", "tiny", "--scale", "0.1", "--settings", str(out / "recommended.json"),
                                     "--set", "ao_rays=2", "--out", str(tmp_path / "frame")])  # fmt: skip
    assert frame.exit_code == 0, frame.output
    settings = json.loads((tmp_path / "frame" / "frame.json").read_text())["settings"]
    assert settings["taa"] == "geometric" and settings["ao_rays"] == 2
    monkeypatch.setattr("shared_scene.executors.CONNECT_SECONDS", 1.0)
    gone = CliRunner().invoke(app, ["tune", "tiny", "--budget-ms", "10", "--scheduler", "tcp://127.0.0.1:9",
                                    "--out", str(tmp_path / "nowhere")])  # fmt: skip
    assert gone.exit_code == 2 and "no Dask scheduler answered" in gone.output


@pytest.mark.slow
def test_ground_truth_merged_from_two_workers_equals_the_one_process_render():
    """The seeds of a reference set spread over a LocalCluster of 2 workers and merged here: every stage's mean and
    variance equal the one-process render's, bit for bit (the same seeds and passes, and the one-bounce count the
    pilot chose here, which the workers take)."""
    from offline import render_reference

    scene, settings = builtin.get("tiny"), ReferenceSettings(spp=2, seeds=4, mesh_factor=0.5, scale=0.1)
    alone = render_reference(scene, settings)
    cluster = DaskExecutor("local", local_workers=2)
    try:
        merged = render_reference(scene, settings, executor=cluster)
    finally:
        cluster.close()
    assert set(merged.stages) == set(alone.stages)
    for name, stage in alone.stages.items():
        assert np.array_equal(merged.stages[name].mean, stage.mean) and np.array_equal(
            merged.stages[name].variance, stage.variance
        ), name
    assert np.array_equal(merged.ao.mean, alone.ao.mean) and np.array_equal(merged.aovs.depth, alone.aovs.depth)
    assert merged.identity == alone.identity and "workers_s" in merged.timing
    assert merged.settings.one_bounce_spp == alone.settings.one_bounce_spp > 0


def test_the_replayed_error_is_the_trials_and_its_gradient_is_the_finite_difference(problem):
    """Over a recording of the sequence, the TAA error replayed at the trial's settings equals the black-box trial's
    relMSE; its AD gradient in α and γ agrees with a central difference within 5 %; Adam from α = 0.5 lowers it."""
    from tuning import gradient
    from tuning.objective import evaluate

    settings = FrameSettings(taa="variance", taa_alpha=0.2, taa_gamma=1.0, ao_distance=TRUTH.ao_distance)
    recording = gradient.record(problem, settings)
    replayed = gradient.replay_loss(recording, problem, settings)[0]
    assert replayed == pytest.approx(evaluate(problem, settings)["relmse"], rel=1e-5)
    loss, slope = gradient.loss_and_gradient(recording, problem, settings, ["taa_alpha", "taa_gamma"])
    for name in ("taa_alpha", "taa_gamma"):
        h = 1e-3
        ahead = gradient.replay_loss(recording, problem, settings.replace(**{name: getattr(settings, name) + h}))[0]
        behind = gradient.replay_loss(recording, problem, settings.replace(**{name: getattr(settings, name) - h}))[0]
        assert slope[name] == pytest.approx((ahead - behind) / (2 * h), rel=0.05), name
    steps = gradient.descend(problem, settings.replace(taa_alpha=0.5), {"taa_alpha": (0.03, 0.5)}, steps=4, rate=0.1)
    assert steps[-1].loss < steps[0].loss


@pytest.mark.parametrize(
    "args, field",
    [
        (("--sampler", "random"), "TuneJob.sampler"),
        (("--frames", 4, "--warmup", 4), "TuneJob.warmup"),
        (("--objective", "radiant"), "--objective"),
    ],
)
def test_a_tune_that_cannot_run_is_refused_naming_the_field(tmp_path, args, field):
    """The tune's own record checks the sampler and that the warm-up leaves frames to score: exit code 2 before any
    ground truth is rendered (nothing written)."""
    from typer.testing import CliRunner

    from claybench.cli import app
    from claybench.jobs import TuneJob

    r = CliRunner().invoke(app, ["tune", "tiny", "--budget-ms", "10", *map(str, args), "--out", str(tmp_path / "t")])
    assert r.exit_code == 2 and field in r.output and not (tmp_path / "t").exists()
    own = {"--sampler": {"sampler": "random"}, "--frames": {"frames": 4, "warmup": 4}}
    with pytest.raises(ClaybenchError, match=field):
        TuneJob(budget_ms=10.0, **own.get(args[0], {"objective": "radiant"}))
    if args[0] == "--objective":
        assert "modelled, radiance" in r.output  # the values it takes


def test_trials_of_one_problem_share_its_points_and_score_as_if_built_anew(monkeypatch):
    """The second trial of a problem builds no points (its instants were drawn by the first) and scores bit for bit
    as a trial whose points are built anew; the rebuild a frame costs is in its ``ms`` (frame 0's, the scene's
    loading, is not)."""
    import realtime.lod
    from comparisons.modelled import ModelledReference
    from tuning import objective

    scene = builtin.get("tiny").scaled(0.05)
    w, h = scene.camera.resolution
    grey = np.full((2, h, w, 3), 0.2)  # HDR-FLIP needs a reference with a range of exposures: not black
    problem = Problem(scene, grey, grey * 1e-3, ModelledReference((), (), grey, grey * 1e-3), 2, 1)
    settings = FrameSettings(ao_rays=1)
    builds = []
    build_lods = realtime.lod.build_lods
    monkeypatch.setattr("realtime.sequence.build_lods", lambda *a, **k: builds.append(1) or build_lods(*a, **k))
    objective._POINTS.clear()
    first = objective.evaluate(problem, settings)
    built = len(builds)
    second = objective.evaluate(problem, settings)
    assert built == len(problem.scene.models) and len(builds) == built
    objective._POINTS.clear()
    fresh = objective.evaluate(problem, settings)
    assert {k: v for k, v in second.items() if k != "ms"} == {k: v for k, v in fresh.items() if k != "ms"}
    assert first["relmse"] == second["relmse"]

    update = objective.ScenePoints.update
    monkeypatch.setattr(objective.ScenePoints, "update", lambda self, scene: {**update(self, scene), "moved": 5e3})
    objective._POINTS.clear()
    slow = objective.evaluate(problem, settings)  # each frame's clouds "rebuilt" in 5 s
    assert slow["ms"] >= 5e3 > fresh["ms"]


def _two_hosts(job) -> dict:
    """:func:`_fake` measured on two hosts: host ``b`` the 4-ray trials (fewer), ``a`` the others, ``b`` 100× faster."""
    metrics = _fake(job)
    on_b = job[1].ao_rays == 4
    return {**metrics, "host": "b" if on_b else "a", "ms": metrics["ms"] / (100.0 if on_b else 1.0)}


def test_tpe_searches_and_the_pareto_is_per_host_with_the_recommendation_on_the_host_that_measured_most(tmp_path):
    """The TPE sampler completes its trials (the same ones from the same seed); each host's Pareto set holds only
    its own trials, none beaten in both error and ms by another of that host; the recommendation is the
    lowest-error trial within the budget among the Pareto set of the host that measured most, even where the
    other host's times (not comparable) are all lower."""
    first = tune(fake_problem(), FAKE_SPACE, 12, tmp_path / "a", LocalExecutor(), 1e9, "tpe", seed=4, run=_two_hosts)
    again = tune(fake_problem(), FAKE_SPACE, 12, tmp_path / "b", LocalExecutor(), 1e9, "tpe", seed=4, run=_two_hosts)
    assert len(first.trials) == 12 and [t.values for t in first.trials] == [t.values for t in again.trials]
    hosts = {t.metrics["host"] for t in first.trials}
    assert hosts == {"a", "b"} and set(first.pareto) == hosts
    for host, front in first.pareto.items():
        mine = [t for t in first.trials if t.metrics["host"] == host]
        assert {t.number for t in front} <= {t.number for t in mine}
        for r in front:
            assert not any(
                o.metrics["relmse_modelled"] <= r.metrics["relmse_modelled"] and o.metrics["ms"] < r.metrics["ms"]
                for o in mine
            )
    most = max(hosts, key=lambda h: sum(t.metrics["host"] == h for t in first.trials))
    assert first.recommended.metrics["host"] == most
    assert first.recommended == min(first.pareto[most], key=lambda r: r.metrics["relmse_modelled"])


def _pid(_) -> int:
    """This process's id, after long enough (0.2 s) that a pool's other worker takes the next job."""
    import os
    import time

    time.sleep(0.2)
    return os.getpid()


def test_processes_are_a_pool_of_local_processes():
    """``--processes 2``: the jobs run in two other processes, each result with its job's index."""
    import os

    from shared_scene.executors import executor

    pool = executor(processes=2)
    try:
        results = list(pool.map(_pid, range(8)))
    finally:
        pool.close()
    assert sorted(i for i, _ in results) == list(range(8))
    pids = {pid for _, pid in results}
    assert len(pids) == 2 and os.getpid() not in pids and pool.workers == 2


def test_the_tunes_memory_estimate_counts_each_local_workers_points_and_trial():
    """Refused under a tiny --memory-limit, the estimate grows by the same amount for each further local process,
    and that amount is more than a worker's sequence and problem: its own point clouds too."""
    import re

    from typer.testing import CliRunner

    from claybench.cli import app
    from claybench.jobs import TuneJob
    from claybench.tune import PROBLEM_BYTES_PER_PIXEL_FRAME
    from realtime.memory import sequence_bytes

    def needs(processes: int) -> float:
        args = ["tune", "tiny", "--budget-ms", "10", "--memory-limit", "0.0001", "--processes", str(processes)]
        r = CliRunner().invoke(app, args)
        assert r.exit_code == 2 and "the tune's trials" in r.output, r.output
        return float(re.search(r"needs about ([\d.]+) MiB", r.output.replace("\n", " ")).group(1)) * 2**20

    one, two, three = needs(1), needs(2), needs(3)
    assert three - two == pytest.approx(two - one, abs=0.2 * 2**20)
    own = TuneJob(budget_ms=10.0)
    w, h = (round(own.reference.scale * n) for n in builtin.get("tiny").camera.resolution)
    trial = sequence_bytes(w * h, own.frames, own.runs) + own.frames * w * h * PROBLEM_BYTES_PER_PIXEL_FRAME
    assert two - one > trial + 2**20  # and at least a MiB of points

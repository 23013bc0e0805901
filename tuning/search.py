"""The search: an Optuna study of (error, ms per frame) over a :class:`~tuning.space.SearchSpace`, its Pareto set
and the settings it recommends within a frame budget. The error is the objective's relMSE
(:data:`tuning.objective.OBJECTIVES`): by default against the modelled reference (``"modelled"``), or against the
full one (``"radiance"``).

- Samplers: NSGA-II (``"nsga2"``, Optuna's multi-objective default), TPE (``"tpe"``), or every point of the space's
  grid (``"grid"``, :meth:`SearchSpace.grid`, each queued as a trial). The first trial is always the space's base
  settings (the defaults), which the report sets beside the recommendation.
- Trials are asked in batches of the executor's width, run there (:mod:`shared_scene.executors`), and told back;
  a worker renders and times its own trial, so each result carries the host that measured it (:mod:`tuning.objective`).
- Resuming: the study is stored in SQLite beside the output (:data:`STUDY`), one study per objective, and every
  trial's result is cached under ``trials/<key>.json`` by the hash of the problem (scene, ground truth, frames, runs,
  seed) and the settings. A result holds both errors (every one of :data:`tuning.objective.METRICS`; one that lacks
  any is measured again), so a tune stopped at any point and run again continues from the trials it completed, a
  tune of the other objective in the same folder reruns none whose result it already has, and no study mixes the
  errors of two objectives.
- The Pareto set of each host (timings are compared only between trials measured on one host) is the trials no
  other trial of that host beats in both error and ms; with one host it is Optuna's ``best_trials``. The
  recommendation is the lowest-error trial of the host that measured most trials, among those within
  ``budget_ms``.
"""

from __future__ import annotations

import hashlib
import json
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from realtime import FrameSettings
from shared_scene.cache import KEY_DIGITS
from shared_scene.files import atomic_write

from .objective import METRICS, OBJECTIVES, Problem, evaluate
from .space import SearchSpace

STUDY = "study.db"
STUDY_NAME = "claybench-tune"
TRIALS = "trials"
SAMPLERS = ("nsga2", "tpe", "grid")


@dataclass(frozen=True)
class TrialRecord:
    """A completed trial: its number, the searched values, and its metrics (:data:`tuning.objective.METRICS`,
    ``host``)."""

    number: int
    values: dict
    metrics: dict

    def as_dict(self) -> dict:
        return {"number": self.number, "values": self.values, "metrics": self.metrics}


@dataclass(frozen=True)
class TuneResult:
    """Every completed trial, the Pareto set per host, the recommended trial within ``budget_ms`` (None when no
    trial fits) and the base settings' trial, under ``objective``; ``modelled``: the stages the modelled reference
    sums and the share of the full one it leaves out (``stages``, ``unmodelled_share``)."""

    trials: list[TrialRecord]
    pareto: dict[str, list[TrialRecord]]
    recommended: TrialRecord | None
    baseline: TrialRecord | None
    budget_ms: float
    space: SearchSpace
    objective: str
    modelled: dict

    @property
    def error(self) -> str:
        """The metric the tune minimised (:data:`tuning.objective.OBJECTIVES`)."""
        return OBJECTIVES[self.objective]

    def recommended_settings(self) -> FrameSettings | None:
        return None if self.recommended is None else self.space.settings(self.recommended.values)


def run_trial(job: tuple[Problem, FrameSettings]) -> dict:
    """One trial where the executor put it (a module-level function, so it pickles for worker processes)."""
    problem, settings = job
    return evaluate(problem, settings)


def trial_key(problem: Problem, settings: FrameSettings) -> str:
    """24 hex digits of SHA-256 over what decides a trial's errors: the problem (:attr:`Problem.digest`) and the
    settings."""
    return hashlib.sha256(f"{problem.digest} {settings.key()}".encode()).hexdigest()[:KEY_DIGITS]


def _sampler(kind: str, space: SearchSpace, seed: int, grid_points: int):
    import optuna

    if kind == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed)
    if kind == "tpe":
        return optuna.samplers.TPESampler(seed=seed, multivariate=True)
    return optuna.samplers.RandomSampler(seed=seed)  # the grid's points are all queued: it never draws one


def _suggest(trial, space: SearchSpace) -> dict:
    """The trial's values, drawn by its sampler from each parameter's range or choices."""
    out = {}
    for p in space.parameters:
        if p.kind == "choice":
            out[p.name] = trial.suggest_categorical(p.name, list(p.choices))
        elif p.kind == "int":
            out[p.name] = trial.suggest_int(p.name, int(p.low), int(p.high), step=p.step, log=p.log)
        else:
            out[p.name] = trial.suggest_float(p.name, p.low, p.high, log=p.log)
    return out


def open_study(
    out_dir: Path, space: SearchSpace, sampler: str = "nsga2", seed: int = 0, grid_points: int = 3,
    objective: str = "modelled",
):  # fmt: skip
    """The tune's study of ``objective`` in ``out_dir/study.db``, created (its first trial queued with the base
    settings) or loaded."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    study = optuna.create_study(
        study_name=f"{STUDY_NAME}-{objective}", storage=f"sqlite:///{Path(out_dir) / STUDY}", load_if_exists=True,
        directions=["minimize", "minimize"], sampler=_sampler(sampler, space, seed, grid_points),
    )  # fmt: skip
    if not study.trials:
        study.enqueue_trial({p.name: getattr(space.base, p.name) for p in space.parameters})
        for point in space.grid(grid_points) if sampler == "grid" else ():
            study.enqueue_trial(point)
    return study


def _cached(out_dir: Path, key: str) -> dict | None:
    """The cached result of a trial, None when there is none, it is damaged, or it lacks one of
    :data:`tuning.objective.METRICS` (written before that metric was measured): each is measured again."""
    path = Path(out_dir) / TRIALS / f"{key}.json"
    if not path.is_file():
        return None
    try:
        result = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return result if isinstance(result, dict) and set(METRICS) <= set(result) else None


def tune(
    problem: Problem,
    space: SearchSpace,
    trials: int,
    out_dir: Path,
    executor,
    budget_ms: float,
    sampler: str = "nsga2",
    seed: int = 0,
    grid_points: int = 3,
    on_trial: Callable[[TrialRecord, int], None] | None = None,
    run: Callable = run_trial,
    objective: str = "modelled",
) -> TuneResult:
    """Complete ``trials`` trials of the study of ``objective`` in ``out_dir`` (module docstring), counting those a
    previous run completed (with the grid sampler: every grid point and the base settings, whatever ``trials``
    says); ``on_trial(record, total)`` after each. ``run`` evaluates a (problem, settings) job."""
    import optuna

    out_dir = Path(out_dir)
    error = OBJECTIVES[objective]
    if sampler == "grid":
        trials = len(space.grid(grid_points)) + 1  # every point, and the base settings first
    study = open_study(out_dir, space, sampler, seed, grid_points, objective)
    done = sum(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)
    while done < trials:
        asked = [study.ask() for _ in range(min(executor.workers, trials - done))]
        values = [_suggest(t, space) for t in asked]
        keys = [trial_key(problem, space.settings(v)) for v in values]
        results = {i: _cached(out_dir, key) for i, key in enumerate(keys)}
        missing = [i for i, r in results.items() if r is None]
        jobs = [(problem, space.settings(values[i])) for i in missing]
        for j, metrics in executor.map(run, jobs):
            i = missing[j]
            results[i] = metrics
            text = json.dumps(metrics, indent=1) + "\n"
            atomic_write(out_dir / TRIALS / f"{keys[i]}.json", lambda tmp, text=text: tmp.write_text(text))
        for i, trial in enumerate(asked):
            trial.set_user_attr("metrics", results[i])
            study.tell(trial, [results[i][error], results[i]["ms"]])
            done += 1
            if on_trial is not None:
                on_trial(TrialRecord(trial.number, values[i], results[i]), trials)
    modelled = {"stages": list(problem.modelled.stages), "unmodelled_share": problem.unmodelled_share}
    return summarise(study, space, budget_ms, objective, modelled)


def summarise(study, space: SearchSpace, budget_ms: float, objective: str, modelled: dict) -> TuneResult:
    """The completed trials of ``study`` (of ``objective``), their Pareto sets per host and the recommendation
    (module docstring)."""
    import optuna

    error = OBJECTIVES[objective]
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    records = [TrialRecord(t.number, dict(t.params), t.user_attrs["metrics"]) for t in complete]
    by_host: dict[str, list[TrialRecord]] = {}
    for r in records:
        by_host.setdefault(r.metrics["host"], []).append(r)
    pareto = {host: pareto_front(group, error) for host, group in by_host.items()}
    recommended = None
    if records:
        host = Counter(r.metrics["host"] for r in records).most_common(1)[0][0]
        within = [r for r in pareto[host] if r.metrics["ms"] <= budget_ms]
        recommended = min(within, key=lambda r: r.metrics[error], default=None)
    baseline = next((r for r in records if r.number == 0), None)
    return TuneResult(records, pareto, recommended, baseline, budget_ms, space, objective, modelled)


def pareto_front(records: list[TrialRecord], error: str) -> list[TrialRecord]:
    """The records no other record beats in both the ``error`` metric and ms (at least as good in both, better in
    one), by that error, each setting once."""

    def beats(a: TrialRecord, b: TrialRecord) -> bool:
        ea, eb, ta, tb = a.metrics[error], b.metrics[error], a.metrics["ms"], b.metrics["ms"]
        return ea <= eb and ta <= tb and (ea < eb or ta < tb)

    front, seen = [], set()
    for r in sorted(records, key=lambda r: (r.metrics[error], r.metrics["ms"], r.number)):
        settings = json.dumps(r.values, sort_keys=True)
        if settings not in seen and not any(beats(o, r) for o in records):
            seen.add(settings)  # a sampler may propose the same settings twice: list them once
            front.append(r)
    return front

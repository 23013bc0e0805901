"""Benchmark of a tune's trials: trials per hour with every trial building the scene's points, and with the
trials of one problem sharing them (:func:`tuning.objective.problem_points`), in the same run, alternating.

Two tunes: the demo's (the default scene at 160×90, 6 frames × 2 runs, the grid of TAA mode × AO rays:
:data:`claybench.demo.DEMO_TUNE`) and the default space (:data:`tuning.space.DEFAULT_SPACE`) on the default scene
at the tune's own scale (320×180, 12 frames × 2 runs: :class:`claybench.jobs.TuneJob`'s defaults), ``--trials``
settings drawn at random from its grid of 2 points per parameter. Each trial is
:func:`tuning.objective.evaluate`, scored against a stand-in ground truth of the right shape (the ground truth is
rendered once per tune, not per trial, and scoring costs the same whatever it holds). One warm-up trial per tune
compiles the kernels first; C (5M sorted scatter, the in-run reference of every benchmark) is printed beside.

    python scripts/bench_tune.py [--trials 4] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

TARGET_RATIO = 2.0  # the demo's tune: at least twice the trials per hour


def stand_in(scene, frames: int, warmup: int, runs: int):
    """A :class:`tuning.objective.Problem` of ``scene`` whose ground truth and modelled reference are grey."""
    from comparisons.modelled import ModelledReference
    from tuning.objective import Problem

    w, h = scene.camera.resolution
    grey = np.full((frames, h, w, 3), 0.2, dtype=np.float32)
    variance = np.full_like(grey, 1e-4)
    return Problem(scene, grey, variance, ModelledReference((), (), grey, variance), frames, warmup, runs)


def trial_seconds(problem, settings, shared: bool) -> float:
    """Wall seconds of one trial, its points shared with the earlier trials of the problem or built anew."""
    import drjit as dr

    from tuning import objective

    if not shared:
        objective._POINTS.clear()
    dr.sync_thread()
    start = time.perf_counter()
    objective.evaluate(problem, settings)
    dr.sync_thread()
    return time.perf_counter() - start


def bench_tune(name: str, problem, settings: list) -> dict:
    """Trials per hour over ``settings`` (each once built anew, once shared, alternating), after a warm-up trial."""
    trial_seconds(problem, settings[0], shared=True)
    fresh, shared = [], []
    for s in settings:
        fresh.append(trial_seconds(problem, s, shared=False))
        trial_seconds(problem, s, shared=True)  # the instants built again: the next shared trial reuses them
        shared.append(trial_seconds(problem, s, shared=True))
    per_hour = {k: 3600.0 / float(np.median(v)) for k, v in (("fresh", fresh), ("shared", shared))}
    return {"tune": name, "trials": len(settings), "fresh_s": fresh, "shared_s": shared, "per_hour": per_hour}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=4)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

    from bench_common import c_milliseconds

    from claybench.demo import DEMO_TUNE
    from claybench.jobs import TuneJob
    from shared_scene import builtin
    from shared_scene.backend import select
    from tuning.space import DEFAULT_SPACE

    c_ms = c_milliseconds()
    scene = builtin.get("default")
    demo = DEMO_TUNE
    demo_problem = stand_in(scene.scaled(demo.reference.scale), demo.frames, demo.warmup, demo.runs)
    demo_settings = [demo.space.settings(p) for p in demo.space.grid(3)]
    own = TuneJob(budget_ms=1.0)
    default_problem = stand_in(scene.scaled(own.reference.scale), own.frames, own.warmup, own.runs)
    grid = DEFAULT_SPACE.grid(2)
    drawn = np.random.default_rng(0).choice(len(grid), args.trials, replace=False)
    default_settings = [DEFAULT_SPACE.settings(grid[i]) for i in drawn]
    rows = [bench_tune("demo (grid of 4)", demo_problem, demo_settings)]
    rows.append(bench_tune(f"default space, {args.trials} drawn", default_problem, default_settings))
    table = Table(title=f"tune trials ({select().name}); C = {c_ms:.1f} ms (5M sorted scatter_reduce(Min))")
    for col in ("tune", "trials", "s/trial built anew", "s/trial shared", "per hour anew", "per hour shared", "ratio"):
        table.add_column(col, justify="left" if col == "tune" else "right")
    for r in rows:
        ratio = r["per_hour"]["shared"] / r["per_hour"]["fresh"]
        r["ratio"] = ratio
        table.add_row(
            r["tune"], str(r["trials"]), f"{np.median(r['fresh_s']):.2f}", f"{np.median(r['shared_s']):.2f}",
            f"{r['per_hour']['fresh']:.0f}", f"{r['per_hour']['shared']:.0f}", f"{ratio:.2f}",
        )  # fmt: skip
    Console(width=160).print(table)
    print(f"target: the demo's tune >= {TARGET_RATIO:g}x the trials per hour")
    if args.json:
        args.json.write_text(json.dumps({"c_ms": c_ms, "target_ratio": TARGET_RATIO, "tunes": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Gradient descent on TAA's α and γ against the black-box search, with the same budget of trials.

On one sequence (default ``seq_orbit``, at 1/8 of its resolution, 12 frames, 4 warm-up, 2 runs, against per-frame
ground truth of 2 seeds × 16 spp), the variance-clip mode's α ∈ [0.03, 0.5] (log) and γ ∈ [0.25, 3]:

- **black box**: ``--trials`` trials of NSGA-II and of TPE (:func:`tuning.search.tune`), each rendering the sequence;
- **gradient**: the sequence rendered once, then ``--trials`` Adam steps on the replayed error
  (:mod:`tuning.gradient`), from the defaults.

Printed and written as JSON (``--json PATH``): the best relMSE each reached, after how many trials or steps it came
within 1 % of its own best, and the wall seconds (ground truth excluded; it is cached and shared). The gradient's
final point is checked by rendering it as a black-box trial.

    python scripts/bench_tune_gradient.py [--scene seq_orbit] [--trials 12] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table


def within(curve: list[float], tolerance: float = 0.01) -> int:
    """The first index at which the running best of ``curve`` comes within ``tolerance`` of its final best."""
    best = np.minimum.accumulate(curve)
    return int(np.argmax(best <= best[-1] * (1 + tolerance))) + 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default="seq_orbit")
    ap.add_argument("--trials", type=int, default=12)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

    from claybench.jobs import Job, TruthJob
    from claybench.pipeline import frame_references
    from offline import ReferenceSettings
    from realtime import FrameSettings
    from shared_scene import builtin
    from shared_scene.executors import LocalExecutor
    from tuning import gradient
    from tuning.objective import Problem, evaluate
    from tuning.search import tune
    from tuning.space import Parameter, SearchSpace

    truth = ReferenceSettings(spp=16, seeds=2, mesh_factor=1.0, scale=0.125)
    scene, frames, warmup = builtin.get(args.scene), 12, 4
    refs = frame_references(scene, Job(source=args.scene), TruthJob(truth), frames, FrameSettings().frame_dt)
    problem = Problem.of(scene.scaled(truth.scale), refs, warmup, runs=2)
    base = FrameSettings(taa="variance", ao_distance=truth.ao_distance)
    bounds = {"taa_alpha": (0.03, 0.5), "taa_gamma": (0.25, 3.0)}
    alpha = Parameter("taa_alpha", "float", *bounds["taa_alpha"], log=True)
    space = SearchSpace((alpha, Parameter("taa_gamma", "float", *bounds["taa_gamma"])), base)
    rows = []
    for sampler in ("nsga2", "tpe"):
        with tempfile.TemporaryDirectory() as folder:
            start = time.perf_counter()
            result = tune(
                problem, space, args.trials, Path(folder), LocalExecutor(), 1e9, sampler=sampler, seed=0,
                objective="radiance",  # the replayed error is the relMSE against the full reference
            )  # fmt: skip
            seconds = time.perf_counter() - start
        curve = [r.metrics["relmse"] for r in sorted(result.trials, key=lambda r: r.number)]
        best = min(result.trials, key=lambda r: r.metrics["relmse"])
        rows.append({"method": f"black box ({sampler})", "best_relmse": min(curve), "to_within_1pc": within(curve),
                     "seconds": seconds, "knobs": best.values})  # fmt: skip
    steps = gradient.descend(problem, base, bounds, steps=args.trials)
    curve = [s.loss for s in steps]
    best = min(steps, key=lambda s: s.loss)
    check = evaluate(problem, base.replace(**best.knobs))["relmse"]
    rows.append({"method": "gradient (Adam)", "best_relmse": min(curve), "to_within_1pc": within(curve),
                 "seconds": steps[-1].seconds, "knobs": best.knobs, "rendered_check": check})  # fmt: skip
    table = Table(title=f"TAA α, γ on {args.scene} at {problem.scene.camera.resolution}: {args.trials} trials each")
    for col in ("method", "best relMSE", "trials to within 1 %", "seconds", "α", "γ"):
        table.add_column(col, justify="left" if col == "method" else "right")
    for r in rows:
        table.add_row(r["method"], f"{r['best_relmse']:.5g}", str(r["to_within_1pc"]), f"{r['seconds']:.1f}",
                      f"{r['knobs']['taa_alpha']:.3f}", f"{r['knobs']['taa_gamma']:.3f}")  # fmt: skip
    Console(width=160).print(table)
    print(f"the gradient's best point rendered as a trial: relMSE {check:.5g} (replayed {rows[-1]['best_relmse']:.5g})")
    if args.json:
        args.json.write_text(json.dumps({"scene": args.scene, "trials": args.trials, "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

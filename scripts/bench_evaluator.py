"""Benchmark of the hierarchical evaluator against brute force, on the built-in models and fidget's sphere fold.

Each model runs in a fresh process with an empty Dr.Jit kernel cache: the first evaluation pays tracing and
compilation, the second does not, and ``CompileTime`` is their difference. ``PeakMemoryBytes`` is that process's
peak resident set. Brute force folds the whole edit list at ``--brute-samples`` random grid nodes; its time for
the dense grid is extrapolated from those (``BruteForceTime``, flagged ``BruteForceExtrapolated``).

The fold's roofline: a dense fold of the whole list, batched as the leaves batch theirs (8 nodes of a 1×4×2 slab
per lane: :func:`shared_scene.field.fold.fold_points`), at ``--brute-samples`` random slabs gives its seconds per
(sample, edit) on this machine, in the same process (``DenseFoldPairTime``). ``FoldWork`` counts the (sample,
edit) pairs the leaves fold (each block's list over its 64 owned nodes and over the 4 nodes of each apron row no
neighbour owns), so ``RooflineTime`` = FoldWork × that rate is what the evaluator would take were its leaves
folded at the dense rate and its descent free, and ``RooflineRatio`` = EvaluatorTime / RooflineTime its distance
to that floor (the descent, the layout and the launches are the rest).

    python scripts/bench_evaluator.py [--resolution 900] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from rich.console import Console

TARGETS = {
    "CullingEfficiency": (">=", 0.995, "models of >= 5k edits"),
    "TimePerPrimPerBlock": ("<=", 2.5e-7, "s"),
    "BruteForceSpeedup": (">=", 20.0, "x"),
    "PeakMemoryBytes": ("<", 4 * 2**30, "bytes, 50k-edit model at 1024^3"),
}
FIDGET_512_MS = {100: 286.0, 1000: 5060.0, 10000: 177000.0}  # ../shared/research/peer-fidget-figures.md


def sphere_fold(n: int):
    """fidget's peer model: n spheres on a shell (centre radius 0.6-0.8, radius 0.05-0.15), smin r = 0.05."""
    from shared_scene.primitives import Ellipsoid
    from shared_scene.scene import Model

    rng = np.random.default_rng(n)
    d = rng.normal(size=(n, 3))
    centres = d / np.linalg.norm(d, axis=1, keepdims=True) * rng.uniform(0.6, 0.8, (n, 1))
    radii = rng.uniform(0.05, 0.15, n)
    edits = tuple(
        Ellipsoid(radii=(float(r),) * 3, translation=tuple(map(float, c)), blend=0.05)
        for c, r in zip(centres, radii, strict=True)
    )
    return Model(name=f"spheres_{n}", edits=edits, resolution=512)


def load_model(name: str):
    if name.startswith("spheres_"):
        return sphere_fold(int(name.split("_")[1]))
    from shared_scene import builtin

    for scene_name in builtin.names():
        for m in builtin.get(scene_name).models:
            if m.name == name:
                return m
    raise KeyError(name)


def fold_work(field) -> int:
    """(sample, edit) pairs the leaves fold: each block's list length × (64 owned nodes + 4 per apron row whose
    neighbour block is absent)."""
    from shared_scene.field.evaluator import APRON_ROWS

    blocks = np.stack([c.numpy() for c in field.block], -1).astype(np.int64).reshape(-1, 3)
    lengths = (field.edit_end.numpy() - field.edit_begin.numpy()).astype(np.int64)
    present = {tuple(b) for b in blocks}
    offsets = APRON_ROWS[:, 2].astype(np.int64)
    missing = np.array([sum(tuple(b + o) not in present for o in offsets) for b in blocks], dtype=np.int64)
    return int(np.sum(lengths * (64 + 4 * missing)))


def dense_pair_time(model, field, samples: int) -> float:
    """Seconds per (sample, edit) of the whole list folded at ``samples`` nodes, 8 per lane in 1×4×2 slabs at random
    places (the best of two)."""
    import drjit as dr

    from shared_scene.backend import array_module
    from shared_scene.field import EditTable, fold_points

    table = EditTable.of(model.edits)
    rng = np.random.default_rng(1)
    lanes = samples // 8
    corner = np.stack([rng.integers(0, max(n - 4, 1), lanes) for n in field.dims], -1).astype(np.uint32)
    _m = array_module()
    base = _m.Array3u(*(_m.UInt32(np.ascontiguousarray(corner[:, i])) for i in range(3)))
    points = tuple(field.node_position(base + _m.Array3u(0, y, z)) for z in range(2) for y in range(4))
    best = float("inf")
    for _ in range(2):
        dr.sync_thread()
        start = time.perf_counter()
        dr.eval([s.distance for s in fold_points(table, points)])
        dr.sync_thread()
        best = min(best, time.perf_counter() - start)
    return best / (8 * lanes * max(table.count, 1))


def brute_force_time(model, field, samples: int) -> float:
    """Seconds to fold the whole list at ``samples`` random nodes of the dense grid (the best of two)."""
    import drjit as dr

    from shared_scene.backend import array_module
    from shared_scene.field import EditTable, fold

    table = EditTable.of(model.edits)
    rng = np.random.default_rng(0)
    nodes = np.stack([rng.integers(0, n, samples) for n in field.dims], -1).astype(np.uint32)
    _m = array_module()
    p = field.node_position(_m.Array3u(*(_m.UInt32(np.ascontiguousarray(nodes[:, i])) for i in range(3))))
    best = float("inf")
    for _ in range(2):
        dr.sync_thread()
        start = time.perf_counter()
        dr.eval(fold(table, p).distance)
        dr.sync_thread()
        best = min(best, time.perf_counter() - start)
    return best


def run_one(name: str, resolution: int, brute_samples: int, queue) -> None:
    """Child process: evaluate twice (cold, warm), time brute force, report the row."""
    import drjit as dr

    from shared_scene.field import evaluate

    model = load_model(name)
    first, cold = evaluate(model, resolution)
    del first  # the warm run reuses its memory, so the peak is that of one evaluation
    field, warm = evaluate(model, resolution)
    sampled = brute_force_time(model, field, brute_samples)
    brute = sampled * float(np.prod(field.dims, dtype=np.float64)) / brute_samples
    per_pair = dense_pair_time(model, field, brute_samples)
    work = fold_work(field)
    dr.sync_thread()
    row = {"Model": name, **warm.row()}
    row.update(
        CompileTime=max(cold.EvaluatorTime - warm.EvaluatorTime, 0.0),
        ColdEvaluatorTime=cold.EvaluatorTime,
        BruteForceTime=brute,
        BruteForceExtrapolated=True,
        BruteForceSamples=brute_samples,
        BruteForceSpeedup=brute / warm.EvaluatorTime,
        DenseFoldPairTime=per_pair,
        FoldWork=work,
        RooflineTime=work * per_pair,
        RooflineRatio=warm.EvaluatorTime / max(work * per_pair, 1e-12),
        PeakMemoryBytes=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
        Backend=dr.backend_v(field.distance).name,
    )
    queue.put(row)


def measure(name: str, resolution: int, brute_samples: int, keep_cache: bool) -> dict:
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    with tempfile.TemporaryDirectory(prefix="drjit-cache-") as cache:
        if not keep_cache:
            os.environ["DRJIT_CACHE_DIR"] = cache
        proc = ctx.Process(target=run_one, args=(name, resolution, brute_samples, queue))
        proc.start()
        row = queue.get()
        proc.join()
    return row


def verdicts(row: dict) -> list[str]:
    out = []
    for key, (op, target, unit) in TARGETS.items():
        if key == "CullingEfficiency" and row["ElementCount"] < 5000:
            continue
        if key == "PeakMemoryBytes" and not (row["ElementCount"] >= 45000 and row["Resolution"] >= 1024):
            continue
        value = row[key]
        ok = value >= target if op == ">=" else value <= target if op == "<=" else value < target
        ratio = value / target
        out.append(
            f"{row['Model']}: {key} {value:.4g} {op} {target:.4g} {unit}: "
            + ("met" if ok else f"MISSED (x{ratio:.2f} of target)")
        )
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, default=900, help="voxels along the longest side (the seed's ~900)")
    ap.add_argument("--models", nargs="*", default=["head_1k", "mech_10k", "head_50k"])
    ap.add_argument(
        "--spheres",
        nargs="*",
        type=int,
        default=[100, 1000, 10000],
        help="fidget's sphere-fold sizes, evaluated at 512^3",
    )
    ap.add_argument(
        "--memory-check",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="also run head_50k at 1024^3 for the peak-memory target",
    )
    ap.add_argument("--brute-samples", type=int, default=1 << 14)
    ap.add_argument("--keep-cache", action="store_true", help="use the normal kernel cache (CompileTime ~ 0)")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from claybench.console import eval_table

    console = Console(width=200)
    jobs = [(m, args.resolution) for m in args.models] + [(f"spheres_{n}", 512) for n in args.spheres]
    if args.memory_check:
        jobs.append(("head_50k", 1024))
    rows = []
    for name, res in jobs:
        console.print(f"[dim]{name} at {res}^3 ...[/]")
        row = measure(name, res, args.brute_samples, args.keep_cache)
        if name.startswith("spheres_"):
            row["FidgetTime512"] = FIDGET_512_MS[int(name.split("_")[1])] / 1000.0
            row["SpeedupVsFidget"] = row["FidgetTime512"] / row["EvaluatorTime"]
        rows.append(row)
    extra = (
        ("Resolution", "{}"),
        ("CompileTime", "{:.2f} s"),
        ("BruteForceTime", "{:.3g} s*"),
        ("BruteForceSpeedup", "{:.0f}x"),
        ("DenseFoldPairTime", "{:.3g} s"),
        ("RooflineTime", "{:.3g} s"),
        ("RooflineRatio", "{:.2f}x"),
        ("PeakMemoryBytes", "{:,}"),
        ("FidgetTime512", "{:.3g} s"),
    )
    console.print(eval_table(rows, title="evaluator benchmark", extra=extra))
    console.print(
        f"* brute force extrapolated from {args.brute_samples:,} random nodes to the dense grid; "
        f"fidget: 2-thread 3D render at 512^3 of the same sphere fold (peer-fidget-figures.md)"
    )
    for line in (v for row in rows for v in verdicts(row)):
        console.print(line)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
        console.print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

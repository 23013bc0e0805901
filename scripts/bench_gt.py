"""Benchmark of the ground truth: a scene's reference (default: the demo, 640×360) and the 50k-edit model's mesh.

Each job runs in a fresh process with an empty mesh cache; ``PeakMemoryBytes`` is that process's peak resident
set. The reference renders every stage (radiance, direct per emitter, fog, AO, AOVs) over ``--seeds`` seeds, the
radiance of ``--spp / --seeds`` samples each (``--spp`` per pixel in all), twice: the one-bounce pass (every other
stage, AO and the AOVs) at the radiance's count ("equal", as before per-stage counts) and at the count the pilot
chooses ("chosen", :mod:`offline.pilot`). Each render time (all after meshing) is split into scene builds, the
pilot, the radiance and the one-bounce pass, and set against the target's denominator: the radiance alone,
rendered by plain ``mi.render`` on the same meshes at ``--spp`` in the same process (after a 1-spp pass that
compiles its kernels, reported apart). The target: the chosen reference ≤ 2× plain. Each stage's measured noise
floor is printed beside the radiance's.

    python scripts/bench_gt.py [--scene default] [--spp 256] [--seeds 4] [--scale 1] [--mesh-model head_50k]
                               [--json PATH]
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
from queue import Empty

from rich.console import Console
from rich.table import Table


def mesh_job(name: str, queue) -> None:
    from offline.render import model_mesh
    from shared_scene import builtin

    model = next(m for s in builtin.names() for m in builtin.get(s).models if m.name == name)
    start = time.perf_counter()
    mm = model_mesh(model)  # the 50k model at 1024³: about 10.6 GB, under the default cap
    queue.put(
        {
            "Job": f"mesh {name}",
            "Seconds": time.perf_counter() - start,
            "Vertices": len(mm.mesh.vertices),
            "Faces": len(mm.mesh.faces),
            "PeakMemoryBytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
        }
    )


def reference_job(scene_name: str, spp: int, seeds: int, scale: float, one_bounce_spp: int, queue) -> None:
    import numpy as np

    from offline import ReferenceSettings, render_reference
    from offline.render import render_seed
    from offline.translate import mitsuba_scene
    from shared_scene import builtin

    scene = builtin.get(scene_name)
    settings = ReferenceSettings(spp=spp // seeds, seeds=seeds, scale=scale, one_bounce_spp=one_bounce_spp)
    ref = render_reference(scene, settings, Path.cwd(), scene_name)
    # The denominator: the radiance stage alone, plain mi.render on the same meshes at the same total spp.
    scaled = scene.scaled(scale)
    start = time.perf_counter()
    plain = mitsuba_scene(scaled, Path.cwd(), ref.meshes, spp, max_depth=settings.max_depth)
    build = time.perf_counter() - start
    first = time.perf_counter()
    np.asarray(render_seed(plain, 1, 0))  # compiles the kernels, so the timed render is run time alone
    compile_s = time.perf_counter() - first
    start = time.perf_counter()
    render_seed(plain, spp, 1)
    plain_s = time.perf_counter() - start
    w, h = scaled.camera.resolution
    t = ref.timing
    queue.put(
        {
            "Job": f"{scene_name} {w}x{h} x {spp} spp, {'chosen' if one_bounce_spp == 0 else 'equal'}",
            "OneBounceSpp": ref.settings.one_bounce_spp * seeds,
            "Seconds": t["meshes_s"] + t["render_s"],
            "MeshSeconds": t["meshes_s"],
            "RenderSeconds": t["render_s"],
            "Split": {k: v for k, v in t.items() if k not in ("meshes_s", "render_s")},
            "PlainBuildSeconds": build,
            "PlainFirstPassSeconds": compile_s,
            "PlainRadianceSeconds": plain_s,
            "RenderOverPlain": t["render_s"] / plain_s,
            "Stages": sorted(ref.stages),
            "Seeds": seeds,
            "NoiseFloorRms": float(ref.radiance.variance.mean() ** 0.5),
            "NoiseFloors": ref.noise_floors(),
            "PeakMemoryBytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
        }
    )


def run(target, *args) -> dict:
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    with tempfile.TemporaryDirectory(prefix="claybench-cache-") as cache:
        os.environ["CLAYBENCH_CACHE"] = cache
        proc = ctx.Process(target=target, args=(*args, queue))
        proc.start()
        while True:
            try:
                row = queue.get(timeout=5)
                break
            except Empty:
                if not proc.is_alive():
                    raise RuntimeError(f"{target.__name__} died with exit code {proc.exitcode}") from None
        proc.join()
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="default")
    ap.add_argument("--spp", type=int, default=256)
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--scale", type=float, default=1.0)
    ap.add_argument("--mesh-model", default="head_50k", help="the model of the mesh-build job ('' skips it)")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    references = [
        run(reference_job, args.scene, args.spp, args.seeds, args.scale, n) for n in (args.spp // args.seeds, 0)
    ]
    rows = list(references)
    if args.mesh_model:
        rows.append(run(mesh_job, args.mesh_model))
    columns = ("Job", "Seconds", "MeshSeconds", "RenderSeconds", "PlainRadianceSeconds", "RenderOverPlain",
               "OneBounceSpp", "Vertices", "Faces", "PeakMemoryBytes")  # fmt: skip
    table = Table(title="ground-truth benchmark")
    for col in columns:
        table.add_column(col, justify="left" if col == "Job" else "right")
    for r in rows:
        table.add_row(*(cell(r.get(c)) for c in columns))
    console = Console(width=200)
    console.print(table)
    split = Table(title="where the render time goes, in units of each job's plain radiance")
    split.add_column("part")
    for r in references:
        split.add_column(f"{r['Job']} (plain {r['PlainRadianceSeconds']:.1f} s)", justify="right")
    for part in references[0]["Split"]:
        split.add_row(part, *(f"{r['Split'].get(part, 0.0) / r['PlainRadianceSeconds']:.2f}" for r in references))
    console.print(split)
    floors = Table(title="noise floors (rms standard error of the mean over the pixels each stage covers)")
    floors.add_column("stage")
    for r in references:
        floors.add_column(f"{r['Job']}: floor", justify="right")
        floors.add_column("the radiance's there", justify="right")
        floors.add_column("ratio", justify="right")
    for stage in references[0]["NoiseFloors"]:
        cells = []
        for r in references:
            f = r["NoiseFloors"][stage]
            cells += [f"{f['floor']:.4g}", f"{f['radiance']:.4g}", f"{f['floor'] / max(f['radiance'], 1e-30):.2f}"]
        floors.add_row(stage, *cells)
    console.print(floors)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


def cell(value) -> str:
    if isinstance(value, float):
        return f"{value:,.2f}"
    return f"{value:,}" if isinstance(value, int) else str(value if value is not None else "-")


if __name__ == "__main__":
    sys.exit(main())

"""Benchmark of the ground truth: the default scene's reference at 640×360 and the 50k-edit model's mesh build.

Each job runs in a fresh process with an empty mesh cache; ``PeakMemoryBytes`` is that process's peak resident
set. The reference renders every stage (radiance, direct per emitter, fog, AO, AOVs) over ``--seeds`` seeds of
``--spp / --seeds`` samples each, so the radiance has ``--spp`` samples per pixel in all.

    python scripts/bench_gt.py [--spp 256] [--seeds 4] [--json PATH]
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


def reference_job(spp: int, seeds: int, queue) -> None:
    from offline import ReferenceSettings, render_reference
    from shared_scene import builtin

    scene = builtin.get("default")
    ref = render_reference(scene, ReferenceSettings(spp=spp // seeds, seeds=seeds), Path.cwd(), "default")
    w, h = scene.camera.resolution
    queue.put(
        {
            "Job": f"default {w}x{h} x {spp} spp",
            "Seconds": ref.timing["meshes_s"] + ref.timing["render_s"],
            "MeshSeconds": ref.timing["meshes_s"],
            "RenderSeconds": ref.timing["render_s"],
            "Stages": sorted(ref.stages),
            "Seeds": seeds,
            "NoiseFloorRms": float(ref.radiance.variance.mean() ** 0.5),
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
    ap.add_argument("--spp", type=int, default=256)
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--mesh-model", default="head_50k")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    rows = [run(reference_job, args.spp, args.seeds), run(mesh_job, args.mesh_model)]
    table = Table(title="ground-truth benchmark")
    for col in ("Job", "Seconds", "MeshSeconds", "RenderSeconds", "Vertices", "Faces", "PeakMemoryBytes"):
        table.add_column(col, justify="left" if col == "Job" else "right")
    for r in rows:
        table.add_row(
            *(
                f"{r[c]:,.1f}"
                if isinstance(r.get(c), float)
                else f"{r[c]:,}"
                if isinstance(r.get(c), int)
                else str(r.get(c, "-"))
                for c in ("Job", "Seconds", "MeshSeconds", "RenderSeconds", "Vertices", "Faces", "PeakMemoryBytes")
            )
        )
    Console(width=160).print(table)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

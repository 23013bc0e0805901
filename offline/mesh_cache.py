"""Ground-truth meshes cached on disk as binary PLY, keyed by the model's content and the mesh resolution, and a
memory estimate that refuses meshing jobs this machine cannot hold.

Cache key: SHA-256 of every edit column (float64 bits) and the resolution; files live in
:func:`shared_scene.cache.cache_folder` ``("meshes")``. PLY vertex properties: ``x y z`` (float64), ``red green blue``
(linear albedo, float32) and ``roughness`` (float32); faces are ``uint8`` count + three ``uint32`` indices. The
mesh's measured geometric error sits beside it as JSON.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from shared_scene.cache import cache_folder
from shared_scene.errors import ClaybenchError
from shared_scene.files import atomic_write
from shared_scene.packing import EditColumns
from shared_scene.scene import Model

from .mesh import Mesh, MeshError
from .translate import ModelMesh

MESH_FORMAT = 1  # bump when meshing changes what a cached file would contain
BYTES_PER_BLOCK = 6_000  # peak bytes per band block while meshing: head_50k at 1024³ peaked at 10.6 GB, 1.87M blocks
DEFAULT_MEMORY_CAP = 16 * 2**30

_VERTEX = np.dtype(
    [("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("red", "<f4"), ("green", "<f4"), ("blue", "<f4"), ("roughness", "<f4")]
)
_FACE = np.dtype([("n", "u1"), ("v", "<u4", (3,))])


def mesh_key(model: Model, resolution: int) -> str:
    """Content hash of the model's edits and the mesh resolution."""
    digest = hashlib.sha256(f"claybench-mesh-{MESH_FORMAT}-{resolution}".encode())
    cols = EditColumns.from_edits(model.edits)
    for name in ("primitive", "op", "params", "translation", "rotation", "scale", "blend", "albedo", "roughness"):
        digest.update(np.ascontiguousarray(getattr(cols, name)).tobytes())
    return digest.hexdigest()[:24]


def cache_path(model: Model, resolution: int) -> Path:
    return cache_folder("meshes") / f"{model.name}-{resolution}-{mesh_key(model, resolution)}.ply"


def write_ply(path: Path, mm: ModelMesh) -> None:
    v = np.empty(len(mm.mesh.vertices), _VERTEX)
    for i, c in enumerate("xyz"):
        v[c] = mm.mesh.vertices[:, i]
    for i, c in enumerate(("red", "green", "blue")):
        v[c] = mm.albedo[:, i]
    v["roughness"] = mm.roughness
    f = np.empty(len(mm.mesh.faces), _FACE)
    f["n"], f["v"] = 3, mm.mesh.faces
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment claybench ground-truth mesh\n"
        f"element vertex {len(v)}\n"
        + "".join(f"property {'double' if n in 'xyz' else 'float'} {n}\n" for n in _VERTEX.names)
        + f"element face {len(f)}\nproperty list uchar uint vertex_indices\nend_header\n"
    )

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as out:
            out.write(header.encode("ascii"))
            out.write(v.tobytes())
            out.write(f.tobytes())

    if mm.error is not None:
        atomic_write(path.with_suffix(".json"), lambda tmp: tmp.write_text(json.dumps(asdict(mm.error))))
    atomic_write(path, write)


def read_ply(path: Path) -> ModelMesh:
    """A PLY written by :func:`write_ply` (the block of each vertex is not stored: it is set to 0)."""
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    lines = data[:end].decode("ascii").splitlines()
    counts = {ln.split()[1]: int(ln.split()[2]) for ln in lines if ln.startswith("element")}
    v = np.frombuffer(data, _VERTEX, counts["vertex"], end)
    f = np.frombuffer(data, _FACE, counts["face"], end + v.nbytes)
    vertices = np.stack([v[c] for c in "xyz"], -1)
    mesh = Mesh(vertices, f["v"].astype(np.uint32), np.zeros(len(v), dtype=np.int64))
    error_path = path.with_suffix(".json")
    error = MeshError(**json.loads(error_path.read_text())) if error_path.is_file() else None
    albedo = np.stack([v[c] for c in ("red", "green", "blue")], -1).astype(np.float64)
    return ModelMesh(mesh, albedo, v["roughness"].astype(np.float64), error)


def estimated_blocks(coarse: tuple[int, int], finer: tuple[int, int], resolution: int) -> float:
    """Band blocks at ``resolution`` from two coarse (resolution, block count) evaluations: blocks grow as
    resolution^e, e fitted to the two (between 2, a smooth surface, and 3); fine detail such as fur gives e > 2."""
    (r1, b1), (r2, b2) = coarse, finer
    e = 2.0 if r2 == r1 or b1 == 0 else float(np.clip(np.log(max(b2, 1) / b1) / np.log(r2 / r1), 2.0, 3.0))
    return b2 * (resolution / r2) ** e


def check_memory(model: Model, resolution: int, blocks: float, cap: int = DEFAULT_MEMORY_CAP) -> int:
    """Estimated peak bytes to mesh ``model`` at ``resolution`` with ``blocks`` band blocks; raises
    :class:`ClaybenchError` above ``cap``."""
    estimate = int(blocks * BYTES_PER_BLOCK)
    if estimate > cap:
        raise ClaybenchError(
            f"model {model.name!r}: meshing at {resolution}^3 needs about {estimate / 2**30:.1f} GiB "
            f"(cap {cap / 2**30:.1f} GiB); lower the model's resolution or raise the cap"
        )
    return estimate

"""Ground-truth meshes cached on disk as binary PLY, keyed by the model's content and the mesh resolution, and a
record beside each that detects a damaged entry.

Cache key: SHA-256 of every edit column (float64 bits) and the resolution; files live in
:func:`shared_scene.cache.cache_folder` ``("meshes")``. PLY vertex properties: ``x y z`` (float64), ``red green blue``
(linear albedo, float32), ``roughness`` (float32) and ``sharp`` (uchar: the vertex is on a sharp feature); faces are
``uint8`` count + three ``uint32`` indices. Beside it,
a JSON record (written last) holds the file's SHA-256 and the mesh's measured geometric error; a file that does not
match its record is rebuilt, with a warning naming it.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from shared_scene.cache import KEY_DIGITS, cache_folder
from shared_scene.errors import DamagedEntry
from shared_scene.files import atomic_write
from shared_scene.packing import EditColumns
from shared_scene.scene import Model

from .mesh import Mesh, MeshError
from .translate import ModelMesh

MESH_FORMAT = 3  # bump when meshing changes what a cached file would contain (2: the hash beside it; 3: sharp features)

_VERTEX = np.dtype(
    [
        ("x", "<f8"),
        ("y", "<f8"),
        ("z", "<f8"),
        ("red", "<f4"),
        ("green", "<f4"),
        ("blue", "<f4"),
        ("roughness", "<f4"),
        ("sharp", "u1"),
    ]
)
_PLY_TYPE = {"<f8": "double", "<f4": "float", "|u1": "uchar"}
_FACE = np.dtype([("n", "u1"), ("v", "<u4", (3,))])


def mesh_key(model: Model, resolution: int) -> str:
    """Content hash of the model's edits and the mesh resolution."""
    digest = hashlib.sha256(f"claybench-mesh-{MESH_FORMAT}-{resolution}".encode())
    cols = EditColumns.from_edits(model.edits)
    for name in ("primitive", "op", "params", "translation", "rotation", "scale", "blend", "albedo", "roughness"):
        digest.update(np.ascontiguousarray(getattr(cols, name)).tobytes())
    return digest.hexdigest()[:KEY_DIGITS]


def cache_path(model: Model, resolution: int) -> Path:
    return cache_folder("meshes") / f"{model.name}-{resolution}-{mesh_key(model, resolution)}.ply"


def write_ply(path: Path, mm: ModelMesh) -> None:
    v = np.empty(len(mm.mesh.vertices), _VERTEX)
    for i, c in enumerate("xyz"):
        v[c] = mm.mesh.vertices[:, i]
    for i, c in enumerate(("red", "green", "blue")):
        v[c] = mm.albedo[:, i]
    v["roughness"] = mm.roughness
    v["sharp"] = mm.mesh.sharp
    f = np.empty(len(mm.mesh.faces), _FACE)
    f["n"], f["v"] = 3, mm.mesh.faces
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment claybench ground-truth mesh\n"
        f"element vertex {len(v)}\n"
        + "".join(f"property {_PLY_TYPE[_VERTEX[n].str]} {n}\n" for n in _VERTEX.names)
        + f"element face {len(f)}\nproperty list uchar uint vertex_indices\nend_header\n"
    )

    data = header.encode("ascii") + v.tobytes() + f.tobytes()
    record = {"sha256": hashlib.sha256(data).hexdigest(), "error": asdict(mm.error) if mm.error else None}
    atomic_write(path, lambda tmp: tmp.write_bytes(data))
    atomic_write(record_path(path), lambda tmp: tmp.write_text(json.dumps(record)))  # last: the entry is complete


def record_path(path: Path) -> Path:
    """The JSON beside a cached PLY: its SHA-256 and the mesh's measured error."""
    return path.with_suffix(".json")


def read_ply(path: Path) -> ModelMesh:
    """A PLY written by :func:`write_ply` (the block of each vertex is not stored: it is set to 0); raises
    :class:`DamagedEntry` saying why when the file is not what :func:`write_ply` recorded beside it: a missing
    record, another hash (truncated, emptied or edited), a malformed header, non-finite vertices or faces that
    index past the vertices."""
    try:
        record = json.loads(record_path(path).read_text())
        data = path.read_bytes()
    except (OSError, ValueError) as exc:
        raise DamagedEntry(f"unreadable ({exc})") from None
    if not isinstance(record, dict) or hashlib.sha256(data).hexdigest() != record.get("sha256"):
        raise DamagedEntry("its content does not match the SHA-256 recorded beside it")
    try:
        end = data.index(b"end_header\n") + len(b"end_header\n")
        lines = data[:end].decode("ascii").splitlines()
        counts = {ln.split()[1]: int(ln.split()[2]) for ln in lines if ln.startswith("element")}
        v = np.frombuffer(data, _VERTEX, counts["vertex"], end)
        f = np.frombuffer(data, _FACE, counts["face"], end + v.nbytes)
    except (ValueError, KeyError, IndexError) as exc:
        raise DamagedEntry(f"not a claybench PLY ({exc})") from None
    vertices = np.stack([v[c] for c in "xyz"], -1)
    if not np.isfinite(vertices).all() or (len(f) and int(f["v"].max()) >= len(v)):
        raise DamagedEntry("non-finite vertices or out-of-range faces")
    mesh = Mesh(vertices, f["v"].astype(np.uint32), np.zeros(len(v), dtype=np.int64), v["sharp"].astype(bool))
    error = MeshError(**record["error"]) if record.get("error") else None
    albedo = np.stack([v[c] for c in ("red", "green", "blue")], -1).astype(np.float64)
    return ModelMesh(mesh, albedo, v["roughness"].astype(np.float64), error)

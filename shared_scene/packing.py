"""Edit lists as flat columns: the layout of the ``.npz`` sidecar and of the device upload.

Columns (N edits): ``primitive`` and ``op`` as names, ``params`` (N, PARAM_STRIDE) in each primitive's field
order (see :meth:`EditBase.params`), ``translation`` (N, 3), ``rotation`` (N, 4) quaternions (w, x, y, z) as
written, ``scale``, ``blend``, ``albedo`` (N, 3), ``roughness``. Floats are float64 so a round trip is exact.
"""

from __future__ import annotations

import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from .primitives import OPERATIONS, PARAM_STRIDE, PRIMITIVE_BY_NAME, EditBase

COLUMN_SHAPES = {
    "primitive": (),
    "op": (),
    "params": (PARAM_STRIDE,),
    "translation": (3,),
    "rotation": (4,),
    "scale": (),
    "blend": (),
    "albedo": (3,),
    "roughness": (),
}


MAX_NAME_CHARS = 32  # the longest primitive or operation name a sidecar may store


def check_members(path, max_rows: int) -> None:
    """Check every column's ``.npy`` header in the sidecar zip (shape, dtype, rows ≤ ``max_rows``) and that the
    member's declared uncompressed size is exactly the header's plus ``rows × row bytes``, reading headers only:
    a compression bomb or an oversized column is refused in milliseconds with bounded memory (a zip member never
    inflates past its declared size)."""
    rows = None
    with zipfile.ZipFile(path) as archive:
        for key, shape in COLUMN_SHAPES.items():
            try:
                info = archive.getinfo(f"{key}.npy")
            except KeyError:
                raise ValueError(f"missing column {key}") from None
            with archive.open(info) as member:
                version = np.lib.format.read_magic(member)
                read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
                found, _, dtype = read(member)
                header = member.tell() if member.seekable() else None
            if len(found) != 1 + len(shape) or tuple(found[1:]) != shape:
                raise ValueError(f"column {key}: shape {found}, expected (N, {', '.join(map(str, shape))})")
            rows = found[0] if rows is None else rows
            if found[0] != rows or rows > max_rows:
                raise ValueError(
                    f"column {key}: {found[0]} edits (one per row in every column), at most {max_rows} per model"
                )
            if dtype.kind == "U" and dtype.itemsize > 4 * MAX_NAME_CHARS or dtype.kind not in "Ufiu":
                raise ValueError(f"column {key}: dtype {dtype} is not a short string or a number")
            expected = (header or 0) + rows * int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
            if header is not None and info.file_size != expected:
                raise ValueError(f"column {key}: declares {info.file_size} bytes, its header implies {expected}")


@dataclass(frozen=True)
class EditColumns:
    primitive: np.ndarray  # (N,) str
    op: np.ndarray  # (N,) str
    params: np.ndarray
    translation: np.ndarray
    rotation: np.ndarray
    scale: np.ndarray
    blend: np.ndarray
    albedo: np.ndarray
    roughness: np.ndarray

    def __len__(self) -> int:
        return len(self.primitive)

    @classmethod
    def from_edits(cls, edits: Sequence[EditBase]) -> EditColumns:
        n = len(edits)
        return cls(
            primitive=np.array([e.type for e in edits], dtype="<U16").reshape(n),
            op=np.array([e.op for e in edits], dtype="<U8").reshape(n),
            params=np.array([e.params() for e in edits], dtype=np.float64).reshape(n, PARAM_STRIDE),
            translation=np.array([e.translation for e in edits], dtype=np.float64).reshape(n, 3),
            rotation=np.array([e.rotation for e in edits], dtype=np.float64).reshape(n, 4),
            scale=np.array([e.scale for e in edits], dtype=np.float64).reshape(n),
            blend=np.array([e.blend for e in edits], dtype=np.float64).reshape(n),
            albedo=np.array([e.albedo for e in edits], dtype=np.float64).reshape(n, 3),
            roughness=np.array([e.roughness for e in edits], dtype=np.float64).reshape(n),
        )

    def records(self) -> list[dict]:
        """Each edit as a scene-file record (a dict, for validation)."""
        cols = {f.name: getattr(self, f.name).tolist() for f in fields(self)}
        out = []
        for i, name in enumerate(cols["primitive"]):
            record = {
                "type": name,
                **{k: cols[k][i] for k in ("op", "blend", "scale", "roughness")},
                **{k: tuple(cols[k][i]) for k in ("translation", "rotation", "albedo")},
            }
            cls = PRIMITIVE_BY_NAME.get(name)
            if cls is not None:
                record.update(cls.shape_from_params(cols["params"][i]))
            out.append(record)
        return out

    def primitive_ids(self) -> np.ndarray:
        return np.array([PRIMITIVE_BY_NAME[n].PRIMITIVE_ID for n in self.primitive], dtype=np.uint32)

    def op_ids(self) -> np.ndarray:
        return np.array([OPERATIONS.index(o) for o in self.op], dtype=np.uint32)

    def save_npz(self, path) -> None:
        with open(path, "wb") as f:
            np.savez_compressed(f, **{f.name: getattr(self, f.name) for f in fields(self)})

    @classmethod
    def load_npz(cls, path, max_rows: int) -> EditColumns:
        """Read a sidecar; raises ValueError naming the column on a missing key, a wrong shape or dtype, more than
        ``max_rows`` edits, or a member whose declared size its header does not imply (:func:`check_members`:
        all before any data is read)."""
        check_members(path, max_rows)
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in COLUMN_SHAPES if k not in data]
            if missing:
                raise ValueError(f"missing column(s) {', '.join(missing)}")
            cols = {k: data[k] for k in COLUMN_SHAPES}
        n = len(cols["primitive"])
        for key, shape in COLUMN_SHAPES.items():
            if cols[key].shape != (n, *shape):
                raise ValueError(f"column {key}: shape {cols[key].shape}, expected {(n, *shape)}")
            if key in ("primitive", "op"):
                if cols[key].dtype.kind != "U":
                    raise ValueError(f"column {key}: expected strings, got dtype {cols[key].dtype}")
            elif cols[key].dtype.kind not in "fiu":
                raise ValueError(f"column {key}: expected numbers, got dtype {cols[key].dtype}")
            else:
                cols[key] = cols[key].astype(np.float64)
        return cls(**cols)

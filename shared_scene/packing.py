"""Edit lists as flat columns: the layout of the ``.npz`` sidecar and of the device upload.

Columns (N edits): ``primitive`` and ``op`` as names, ``params`` (N, PARAM_STRIDE) in each primitive's field
order (see :meth:`EditBase.params`), ``translation`` (N, 3), ``rotation`` (N, 4) quaternions (w, x, y, z) as
written, ``scale``, ``blend``, ``albedo`` (N, 3), ``roughness``. Floats are float64 so a round trip is exact.
"""

from __future__ import annotations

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
    def load_npz(cls, path) -> EditColumns:
        """Read a sidecar; raises ValueError naming the column on a missing key or wrong shape."""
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

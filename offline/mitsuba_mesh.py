"""A :class:`offline.mesh.Mesh` as a Mitsuba ``Mesh`` shape (traced by Embree on the CPU, OptiX on CUDA)."""

from __future__ import annotations

import mitsuba as mi
import numpy as np

from shared_scene.backend import select

from .mesh import Mesh


def mitsuba_variant() -> str:
    """Set (once) and return the Mitsuba variant matching the Dr.Jit backend."""
    variant = select().mitsuba_variant
    if mi.variant() != variant:
        mi.set_variant(variant)
    return variant


def to_mitsuba(mesh: Mesh, name: str, bsdf: dict | None = None) -> mi.Mesh:
    """Vertices and counter-clockwise faces copied into a new ``mi.Mesh`` with an optional BSDF."""
    mitsuba_variant()
    props = mi.Properties()
    if bsdf is not None:
        props["bsdf"] = mi.load_dict(bsdf)
    shape = mi.Mesh(name, vertex_count=len(mesh.vertices), face_count=len(mesh.faces), props=props)
    params = mi.traverse(shape)
    params["vertex_positions"] = mi.Float(np.ascontiguousarray(mesh.vertices, dtype=np.float32).ravel())
    params["faces"] = mi.UInt32(np.ascontiguousarray(mesh.faces, dtype=np.uint32).ravel())
    params.update()
    return shape

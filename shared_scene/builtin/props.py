"""The small sculptures: the critter (``tiny``), and the pedestal, rock and ground slab props."""

from __future__ import annotations

import numpy as np

from ..primitives import (
    Biscuit,
    Cuboid,
    Cylinder,
    EditBase,
    Ellipsoid,
    Markoid,
    Stroke,
    Torus,
)
from ..scene import (
    Model,
)
from .shapes import as_tuple, make_model, quat_axis_angle, quat_y_to, unit_vectors

CRITTER_FUR = (0.55, 0.28, 0.12)
CRITTER_CREAM = (0.80, 0.70, 0.55)


def _critter_body() -> list[EditBase]:
    """Body, head, snout, ears and feet: soft-blended ellipsoids."""
    fur = dict(albedo=CRITTER_FUR, roughness=0.7)
    return [
        Ellipsoid(radii=(0.14, 0.12, 0.16), translation=(0.0, 0.15, 0.0), **fur),
        Ellipsoid(radii=(0.09, 0.085, 0.085), translation=(0.0, 0.28, 0.10), blend=0.05, **fur),
        Ellipsoid(radii=(0.04, 0.03, 0.035), translation=(0.0, 0.255, 0.18), blend=0.03, **fur),
        Ellipsoid(
            radii=(0.025, 0.055, 0.015),
            translation=(0.05, 0.37, 0.08),
            rotation=quat_axis_angle((0, 0, 1), -20.0),
            blend=0.02,
            **fur,
        ),
        Ellipsoid(
            radii=(0.025, 0.055, 0.015),
            translation=(-0.05, 0.37, 0.08),
            rotation=quat_axis_angle((0, 0, 1), 20.0),
            blend=0.02,
            **fur,
        ),
        Ellipsoid(radii=(0.045, 0.03, 0.06), translation=(0.07, 0.03, 0.05), blend=0.03, **fur),
        Ellipsoid(radii=(0.045, 0.03, 0.06), translation=(-0.07, 0.03, 0.05), blend=0.03, **fur),
    ]


def _critter_tail() -> list[EditBase]:
    """A curling tail: one tapered stroke."""
    return [
        Stroke(
            points=((0.0, 0.14, -0.13), (0.0, 0.12, -0.24), (0.0, 0.26, -0.28), (0.0, 0.32, -0.20)),
            radii=(0.035, 0.012),
            blend=0.03,
            albedo=CRITTER_FUR,
            roughness=0.7,
        )
    ]


def _critter_face() -> list[EditBase]:
    """Carved mouth, painted belly and eyes."""
    return [
        Ellipsoid(op="subtract", radii=(0.03, 0.006, 0.03), translation=(0.0, 0.238, 0.205), blend=0.006),
        Ellipsoid(
            op="paint",
            radii=(0.10, 0.09, 0.09),
            translation=(0.0, 0.13, 0.10),
            blend=0.03,
            albedo=CRITTER_CREAM,
            roughness=0.8,
        ),
        Ellipsoid(
            op="paint",
            radii=(0.016, 0.016, 0.016),
            translation=(0.04, 0.30, 0.175),
            blend=0.004,
            albedo=(0.02, 0.02, 0.02),
            roughness=0.2,
        ),
        Ellipsoid(
            op="paint",
            radii=(0.016, 0.016, 0.016),
            translation=(-0.04, 0.30, 0.175),
            blend=0.004,
            albedo=(0.02, 0.02, 0.02),
            roughness=0.2,
        ),
    ]


def critter_model(name: str = "tiny") -> Model:
    """The tiny critter (12 edits, resolution 64)."""
    return make_model(name, [*_critter_body(), *_critter_tail(), *_critter_face()], resolution=64)


STONE = (0.55, 0.52, 0.47)


def pedestal_model(name: str = "pedestal") -> Model:
    """A stone pedestal: plinth, column with torus mouldings and an engraved groove, a biscuit top, a gold band."""
    stone = dict(albedo=STONE, roughness=0.7)
    edits: list[EditBase] = [
        Cuboid(half_extents=(0.30, 0.06, 0.30), rounding=0.015, translation=(0.0, 0.06, 0.0), **stone),
        Cylinder(radius=0.20, half_height=0.30, rounding=0.01, translation=(0.0, 0.42, 0.0), **stone),
        Torus(major_radius=0.20, minor_radius=0.03, translation=(0.0, 0.15, 0.0), blend=0.01, **stone),
        Torus(major_radius=0.20, minor_radius=0.025, translation=(0.0, 0.70, 0.0), blend=0.01, **stone),
        Biscuit(radius=0.27, half_thickness=0.04, translation=(0.0, 0.76, 0.0), blend=0.01, **stone),
        Torus(op="subtract", major_radius=0.205, minor_radius=0.012, translation=(0.0, 0.45, 0.0), blend=0.003),
        Cylinder(
            op="paint",
            radius=0.25,
            half_height=0.018,
            translation=(0.0, 0.55, 0.0),
            albedo=(0.8, 0.55, 0.15),
            roughness=0.25,
        ),
    ]
    return make_model(name, edits, resolution=128)


PEDESTAL_TOP = 0.80


def rock_model(name: str = "rock") -> Model:
    """A boulder: a squashed markoid with blended lumps, chipped facets (subtracted cuboids) and moss paint."""
    rng = np.random.default_rng(3_000)
    stone = dict(albedo=(0.32, 0.30, 0.28), roughness=0.9)
    edits: list[EditBase] = [
        Markoid(radii=(0.40, 0.26, 0.32), powers=(3.0, 2.5, 3.0), translation=(0, 0.22, 0), **stone)
    ]
    for _ in range(6):
        d = unit_vectors(rng.normal(size=3) * (1, 0.5, 1) + (0, 0.3, 0))
        edits.append(
            Ellipsoid(
                radii=as_tuple(0.12 + 0.08 * rng.random(3)),
                translation=as_tuple((0, 0.2, 0) + 0.3 * d),
                blend=0.08,
                **stone,
            )
        )
    for _ in range(5):
        d = unit_vectors(rng.normal(size=3) + (0, 0.6, 0))
        q = quat_y_to(d)
        edits.append(
            Cuboid(
                op="subtract",
                half_extents=(0.3, 0.1, 0.3),
                translation=as_tuple((0, 0.2, 0) + 0.42 * d),
                rotation=q,
                blend=0.02,
            )
        )
    edits.append(
        Ellipsoid(
            op="paint",
            radii=(0.35, 0.15, 0.3),
            translation=(0.05, 0.5, 0.0),
            blend=0.08,
            albedo=(0.12, 0.25, 0.06),
            roughness=0.95,
        )
    )
    return make_model(name, edits, resolution=96)


def ground_model(name: str = "ground") -> Model:
    """A round ground slab (biscuit), top at y = 0, with a painted darker ring."""
    edits: list[EditBase] = [
        Biscuit(
            radius=4.0, half_thickness=0.05, translation=(0.0, -0.05, 0.0), albedo=(0.35, 0.33, 0.30), roughness=0.9
        ),
        Torus(
            op="paint",
            major_radius=1.6,
            minor_radius=0.12,
            translation=(0.0, 0.0, 0.0),
            blend=0.05,
            albedo=(0.22, 0.2, 0.18),
            roughness=0.9,
        ),
    ]
    return make_model(name, edits, resolution=256)

"""The mech's palette, its rigid frames, and the features that cover its armour panels: grooves, rivets, vents,
hatches, pipes, studs, kitbash, engravings, accent paint, hazard stripes and trim."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..primitives import (
    Biscuit,
    Cone,
    Cuboid,
    Cylinder,
    EditBase,
    Pyramid,
    Torus,
    rotation_matrix,
)
from .lion import BLACK
from .shapes import (
    IDENTITY,
    Quat,
    Vec,
    quat_axis_angle,
    quat_mul,
    quat_y_to,
)

ARMOUR = (0.30, 0.33, 0.28)
ARMOUR_DARK = (0.16, 0.17, 0.15)
JOINT = (0.08, 0.08, 0.085)
ACCENT = (0.75, 0.28, 0.04)
HAZARD_YELLOW = (0.80, 0.60, 0.02)
GLASS = (0.02, 0.05, 0.10)
STEEL = (0.55, 0.55, 0.57)


@dataclass(frozen=True)
class Frame:
    """A rigid placement: local points map to ``origin + R(rotation) · p``."""

    origin: Vec
    rotation: Quat = IDENTITY

    @functools.cached_property
    def _matrix(self) -> list[list[float]]:
        return rotation_matrix(self.rotation).tolist()

    def point(self, p: Sequence[float]) -> Vec:
        (a, b, c), (d, e, f), (g, h, i) = self._matrix
        x, y, z = p
        ox, oy, oz = self.origin
        return (ox + a * x + b * y + c * z, oy + d * x + e * y + f * z, oz + g * x + h * y + i * z)

    def turn(self, q: Quat) -> Quat:
        return quat_mul(self.rotation, q)


@dataclass(frozen=True)
class Face:
    """One face of a cuboid part, with 2D coordinates (u, v) on it and the outward normal ``axis``/``sign``."""

    frame: Frame
    axis: int
    sign: float
    u: int
    v: int
    surface: float  # the face's coordinate along ``axis`` in the part's frame

    @functools.cached_property
    def normal(self) -> np.ndarray:
        n = np.zeros(3)
        n[self.axis] = self.sign
        return n

    @functools.cached_property
    def out(self) -> Quat:
        """Rotation taking +y onto the outward normal (for biscuits, pyramids, cones, cylinders)."""
        return self.frame.turn(quat_y_to(self.normal))

    @functools.cached_property
    def along_u(self) -> Quat:
        """Rotation taking +y onto the face's u direction (for pipes lying on the face)."""
        d = np.zeros(3)
        d[self.u] = 1.0
        return self.frame.turn(quat_y_to(d))

    def at(self, pu: float, pv: float, height: float = 0.0) -> Vec:
        """World point at (pu, pv) on the face, ``height`` above it."""
        p = [0.0, 0.0, 0.0]
        p[self.u], p[self.v], p[self.axis] = pu, pv, self.surface + self.sign * height
        return self.frame.point(p)

    def half(self, eu: float, ev: float, en: float) -> Vec:
        """Half extents of a face-aligned cuboid: ``eu``, ``ev`` along the face, ``en`` along the normal."""
        h = [0.0, 0.0, 0.0]
        h[self.u], h[self.v], h[self.axis] = float(eu), float(ev), float(en)
        return (h[0], h[1], h[2])


def _rivet(face: Face, pu, pv, height=0.0, radius=0.009) -> Biscuit:
    return Biscuit(
        radius=radius,
        half_thickness=radius / 2,
        translation=face.at(pu, pv, height),
        rotation=face.out,
        albedo=STEEL,
        roughness=0.3,
    )


def face_grooves(face: Face, hu, hv, nu, nv) -> list[EditBase]:
    """Panel lines: thin subtracted cuboids splitting the face into nu × nv panels."""
    out: list[EditBase] = []
    q = face.frame.rotation
    for i in range(1, nu):
        out.append(
            Cuboid(
                op="subtract",
                half_extents=face.half(0.004, hv, 0.006),
                rotation=q,
                translation=face.at(-hu + 2 * hu * i / nu, 0.0),
            )
        )
    for j in range(1, nv):
        out.append(
            Cuboid(
                op="subtract",
                half_extents=face.half(hu, 0.004, 0.006),
                rotation=q,
                translation=face.at(0.0, -hv + 2 * hv * j / nv),
            )
        )
    return out


def face_rivets(face: Face, hu, hv, spacing) -> list[EditBase]:
    """Rivet rows just inside the face's border."""
    out: list[EditBase] = []
    for extent, fixed, along_u in ((hu, hv, True), (hv, hu, False)):
        count = max(2, int(2 * extent / spacing))
        for side in (-1.0, 1.0):
            for k in range(count + 1):
                t = -extent + 2 * extent * k / count
                pu, pv = (t, side * (fixed - 0.012)) if along_u else (side * (fixed - 0.012), t)
                out.append(_rivet(face, pu, pv))
    return out


def _vent(face, rng, cu, cv, eu, ev) -> list[EditBase]:
    """Rows of subtracted slots with a louvre bar in each."""
    slots = max(2, int(2 * ev / 0.022))
    out: list[EditBase] = []
    for k in range(slots):
        t = cv - ev + 2 * ev * (k + 0.5) / slots
        out.append(
            Cuboid(
                op="subtract",
                half_extents=face.half(eu * 0.8, 0.0055, 0.012),
                translation=face.at(cu, t),
                rotation=face.frame.rotation,
            )
        )
        out.append(
            Cuboid(
                half_extents=face.half(eu * 0.78, 0.0015, 0.004),
                translation=face.at(cu, t, -0.008),
                rotation=face.frame.rotation,
                albedo=JOINT,
                roughness=0.4,
            )
        )
    return out


def _hatch(face, rng, cu, cv, eu, ev) -> list[EditBase]:
    """A raised, rounded access plate with four corner bolts and a recessed handle."""
    q = face.frame.rotation
    out: list[EditBase] = [
        Cuboid(
            half_extents=face.half(eu * 0.85, ev * 0.85, 0.008),
            rounding=0.004,
            translation=face.at(cu, cv),
            rotation=q,
            albedo=ARMOUR,
            roughness=0.45,
        )
    ]
    for du in (-1, 1):
        for dv in (-1, 1):
            out.append(_rivet(face, cu + du * eu * 0.68, cv + dv * ev * 0.68, 0.008, radius=0.007))
    out.append(
        Cuboid(
            op="subtract",
            half_extents=face.half(min(0.02, eu * 0.4), 0.005, 0.006),
            translation=face.at(cu, cv, 0.008),
            rotation=q,
        )
    )
    return out


def _pipe(face, rng, cu, cv, eu, ev) -> list[EditBase]:
    """A pipe lying on the face, held by torus clamps, with end caps."""
    q = face.along_u
    out: list[EditBase] = [
        Cylinder(
            radius=0.012,
            half_height=eu * 0.9,
            translation=face.at(cu, cv, 0.008),
            rotation=q,
            albedo=STEEL,
            roughness=0.3,
            rounding=0.004,
        )
    ]
    for k in (-1, 0, 1):
        out.append(
            Torus(
                major_radius=0.013,
                minor_radius=0.005,
                rotation=q,
                translation=face.at(cu + 0.6 * k * eu, cv, 0.008),
                albedo=JOINT,
            )
        )
    return out


def _studs(face, rng, cu, cv, eu, ev) -> list[EditBase]:
    """A grid of small pyramid studs."""
    n = int(rng.integers(2, 4))
    out: list[EditBase] = []
    for i in range(n):
        for j in range(n):
            out.append(
                Pyramid(
                    half_base=0.011,
                    height=0.012,
                    rotation=face.out,
                    albedo=ARMOUR_DARK,
                    roughness=0.4,
                    translation=face.at(
                        cu + eu * (2 * (i + 0.5) / n - 1) * 0.8, cv + ev * (2 * (j + 0.5) / n - 1) * 0.8
                    ),
                )
            )
    return out


def _kitbash(face, rng, cu, cv, eu, ev) -> list[EditBase]:
    """A cluster of small boxes, cylinders and sensor cones stacked on the face."""
    out: list[EditBase] = []
    q = face.frame.rotation
    for _ in range(int(rng.integers(3, 7))):
        pu, pv = cu + eu * (rng.random() * 1.4 - 0.7), cv + ev * (rng.random() * 1.4 - 0.7)
        size = 0.01 + 0.02 * rng.random()
        kind = rng.integers(0, 3)
        if kind == 0:
            h = 0.005 + 0.015 * rng.random()
            out.append(
                Cuboid(
                    half_extents=face.half(size, size * (0.5 + rng.random()), h),
                    rounding=0.002,
                    translation=face.at(pu, pv, h * 0.5),
                    rotation=q,
                    albedo=ARMOUR_DARK,
                    roughness=0.5,
                )
            )
        elif kind == 1:
            out.append(
                Cylinder(
                    radius=size * 0.7,
                    half_height=0.008 + 0.01 * rng.random(),
                    rounding=0.002,
                    translation=face.at(pu, pv),
                    rotation=face.out,
                    albedo=JOINT,
                    roughness=0.35,
                )
            )
        else:
            out.append(
                Cone(
                    radius_bottom=size * 0.6,
                    radius_top=size * 0.25,
                    half_height=0.012,
                    translation=face.at(pu, pv, 0.008),
                    rotation=face.out,
                    albedo=STEEL,
                    roughness=0.3,
                )
            )
    return out


def _engraving(face, rng, cu, cv, eu, ev) -> list[EditBase]:
    """A serial-number block: a row of short engraved dashes."""
    n = int(rng.integers(4, 9))
    out: list[EditBase] = []
    for k in range(n):
        w = 0.003 + 0.004 * rng.random()
        out.append(
            Cuboid(
                op="subtract",
                half_extents=face.half(w, 0.007, 0.003),
                rotation=face.frame.rotation,
                translation=face.at(cu - eu * 0.7 + 1.4 * eu * (k + 0.5) / n, cv),
            )
        )
    return out


def accent(face, rng, cu, cv, eu, ev) -> list[EditBase]:
    """A panel painted in the accent colour."""
    return [
        Cuboid(
            op="paint",
            half_extents=face.half(eu, ev, 0.03),
            translation=face.at(cu, cv),
            rotation=face.frame.rotation,
            albedo=ACCENT,
            roughness=0.4,
        )
    ]


def hazard(face, rng, cu, cv, eu, ev) -> list[EditBase]:
    """Yellow and black diagonal hazard stripes painted along the panel's lower edge."""
    band = min(ev, 0.03)
    out: list[EditBase] = [
        Cuboid(
            op="paint",
            half_extents=face.half(eu, band, 0.03),
            translation=face.at(cu, cv - ev + band),
            rotation=face.frame.rotation,
            albedo=HAZARD_YELLOW,
            roughness=0.4,
        )
    ]
    bars = max(2, int(eu / band))
    spin = face.frame.turn(quat_axis_angle(face.normal, 45.0))
    for k in range(bars):
        t = -eu + 2 * eu * (k + 0.5) / bars
        out.append(
            Cuboid(
                op="paint",
                half_extents=face.half(0.008 * math.sqrt(2), band * 0.7, 0.03),
                translation=face.at(cu + t, cv - ev + band),
                rotation=spin,
                albedo=BLACK,
                roughness=0.4,
            )
        )
    return out


def _trim(face, rng, cu, cv, eu, ev) -> list[EditBase]:
    """A raised frame of four thin bars around the panel, with a bolt at each corner."""
    q = face.frame.rotation
    t = 0.004
    out: list[EditBase] = [
        Cuboid(
            half_extents=face.half(eu, t, t),
            translation=face.at(cu, cv + dv * (ev - t)),
            rotation=q,
            albedo=ARMOUR_DARK,
            roughness=0.45,
        )
        for dv in (-1, 1)
    ] + [
        Cuboid(
            half_extents=face.half(t, ev, t),
            translation=face.at(cu + du * (eu - t), cv),
            rotation=q,
            albedo=ARMOUR_DARK,
            roughness=0.45,
        )
        for du in (-1, 1)
    ]
    out += [_rivet(face, cu + du * (eu - t), cv + dv * (ev - t), t, radius=0.006) for du in (-1, 1) for dv in (-1, 1)]
    return out


PANEL_FEATURES = (_vent, _hatch, _pipe, _studs, _kitbash, _engraving, accent, hazard, _trim)
FEATURE_ODDS = (0.16, 0.14, 0.08, 0.09, 0.16, 0.09, 0.08, 0.06, 0.14)
FEATURE_CDF = np.cumsum(FEATURE_ODDS)[:-1] / np.sum(FEATURE_ODDS)

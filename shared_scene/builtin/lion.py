"""The lion head (``head_1k``, ``head_50k``): a blended skull, carved features, fangs, a mane of strokes, fur and
paint.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..primitives import (
    Cone,
    EditBase,
    Ellipsoid,
    Stroke,
    Torus,
    TriangularPrism,
    rotation_matrix,
)
from ..scene import (
    Model,
)
from .shapes import (
    IDENTITY,
    Quat,
    Vec,
    as_tuple,
    dab_edits,
    make_model,
    quat_axis_angle,
    quat_mul,
    quat_y_to,
    sphere_edits,
    stroke_edits,
    unit_vectors,
)

FUR_TAN = np.array([0.55, 0.32, 0.13])
MANE_GOLD = np.array([0.36, 0.17, 0.05])
MANE_DARK = np.array([0.09, 0.04, 0.015])
MUZZLE_CREAM = (0.78, 0.68, 0.52)
NOSE_DARK = (0.20, 0.08, 0.07)
BLACK = (0.02, 0.015, 0.012)


@dataclass(frozen=True)
class _Blob:
    """A base ellipsoid of the head, kept as data so strokes and paint can be placed on its surface."""

    centre: Vec
    radii: Vec
    rotation: Quat = IDENTITY
    blend: float = 0.04
    albedo: Vec = tuple(FUR_TAN)

    def edit(self) -> Ellipsoid:
        return Ellipsoid(
            radii=self.radii,
            translation=self.centre,
            rotation=self.rotation,
            blend=self.blend,
            albedo=self.albedo,
            roughness=0.75,
        )


LOWER_JAW_CENTRE = (0.0, -0.11, 0.06)
CHIN_CENTRE = (0.0, -0.145, 0.165)


def _lion_face_blobs() -> list[_Blob]:
    """Skull, brow mass, cheeks, muzzle, whisker pads, chin and jaw of the face."""
    tilt = quat_axis_angle((1, 0, 0), 12.0)  # the muzzle bridge slopes down to the nose
    return [
        _Blob((0.0, 0.09, -0.06), (0.19, 0.17, 0.21), blend=0.0),  # cranium
        _Blob((0.0, 0.12, 0.06), (0.145, 0.11, 0.12)),  # forehead
        _Blob((0.0, 0.085, 0.12), (0.14, 0.06, 0.07), blend=0.03),  # brow mass
        _Blob((0.115, -0.03, 0.07), (0.10, 0.10, 0.11)),  # cheeks
        _Blob((-0.115, -0.03, 0.07), (0.10, 0.10, 0.11)),
        _Blob((0.0, 0.02, 0.17), (0.065, 0.065, 0.11), rotation=tilt),  # muzzle bridge
        _Blob((0.05, -0.055, 0.215), (0.06, 0.05, 0.06), blend=0.03, albedo=MUZZLE_CREAM),  # whisker pads
        _Blob((-0.05, -0.055, 0.215), (0.06, 0.05, 0.06), blend=0.03, albedo=MUZZLE_CREAM),
        _Blob((0.0, -0.075, 0.225), (0.05, 0.03, 0.045), blend=0.02, albedo=MUZZLE_CREAM),  # upper lip
        _Blob(CHIN_CENTRE, (0.06, 0.04, 0.06), blend=0.03, albedo=MUZZLE_CREAM),  # chin
        _Blob(LOWER_JAW_CENTRE, (0.13, 0.08, 0.14), blend=0.05),  # lower jaw
    ]


def _lion_mane_blobs() -> list[_Blob]:
    """The mane's core mass behind the face, the neck, and the bib under the chin (roots of the mane strands)."""
    dark = tuple(MANE_DARK)
    return [
        _Blob((0.0, -0.02, -0.10), (0.30, 0.33, 0.18), blend=0.06, albedo=dark),  # mane mass
        _Blob((0.0, -0.22, -0.10), (0.18, 0.20, 0.18), blend=0.06, albedo=dark),  # neck
        _Blob((0.0, -0.28, -0.01), (0.23, 0.15, 0.15), blend=0.06, albedo=dark),  # bib
    ]


LION_NECK_BOTTOM = -0.42  # lowest point of the neck and bib blobs (the mane hangs lower)
EAR_CENTRES = np.array([[0.13, 0.255, 0.0], [-0.13, 0.255, 0.0]])
EYE_CENTRES = np.array([[0.072, 0.07, 0.185], [-0.072, 0.07, 0.185]])
NOSE_TIP = np.array([0.0, -0.005, 0.285])
MOUTH_CENTRE = np.array([0.0, -0.105, 0.20])


def _lion_ears() -> list[EditBase]:
    """Rounded ears on the top of the head, each with a carved cavity and a dark rim paint."""
    out: list[EditBase] = []
    for c, side in zip(EAR_CENTRES, (1.0, -1.0), strict=True):
        q = quat_mul(quat_axis_angle((0, 0, 1), -25.0 * side), quat_axis_angle((1, 0, 0), -10.0))
        out.append(
            Ellipsoid(
                radii=(0.055, 0.06, 0.025),
                translation=as_tuple(c),
                rotation=q,
                blend=0.025,
                albedo=tuple(FUR_TAN),
                roughness=0.75,
            )
        )
        out.append(
            Ellipsoid(
                op="subtract",
                radii=(0.034, 0.04, 0.02),
                translation=as_tuple(c + (0, -0.005, 0.022)),
                rotation=q,
                blend=0.01,
            )
        )
        out.append(
            Ellipsoid(
                op="paint",
                radii=(0.03, 0.035, 0.03),
                translation=as_tuple(c + (0, -0.005, 0.015)),
                rotation=q,
                blend=0.01,
                albedo=(0.35, 0.18, 0.12),
                roughness=0.8,
            )
        )
    return out


def _lion_eye_sockets() -> list[EditBase]:
    """Carve the eye sockets (soft subtracts)."""
    return [
        Ellipsoid(
            op="subtract",
            radii=(0.04, 0.027, 0.035),
            translation=as_tuple(c),
            blend=0.012,
            rotation=quat_axis_angle((0, 0, 1), -12.0 * np.sign(c[0])),
        )
        for c in EYE_CENTRES
    ]


def _lion_nose_and_mouth() -> list[EditBase]:
    """Nose pad (a downward triangular prism), nostrils, philtrum, mouth line and the slightly open mouth."""
    down = quat_mul(quat_axis_angle((0, 0, 1), 180.0), quat_axis_angle((1, 0, 0), -20.0))
    out: list[EditBase] = [
        TriangularPrism(
            half_width=0.042,
            height=0.042,
            half_depth=0.022,
            translation=as_tuple(NOSE_TIP - (0, 0, 0.02)),
            rotation=down,
            blend=0.012,
            albedo=NOSE_DARK,
            roughness=0.35,
        ),
    ]
    for side in (1.0, -1.0):
        out.append(
            Ellipsoid(
                op="subtract",
                radii=(0.011, 0.006, 0.012),
                blend=0.003,
                translation=as_tuple(NOSE_TIP + (0.018 * side, -0.012, 0.004)),
                rotation=quat_axis_angle((0, 0, 1), 25.0 * side),
            )
        )
    out.append(
        Stroke(
            op="subtract",
            points=((0.0, -0.03, 0.275), (0.0, -0.045, 0.272), (0.0, -0.06, 0.266), (0.0, -0.075, 0.26)),
            radii=(0.005, 0.005),
            blend=0.004,
        )
    )
    for side in (1.0, -1.0):
        out.append(
            Stroke(
                op="subtract",
                points=(
                    (0.0, -0.075, 0.258),
                    (0.04 * side, -0.095, 0.25),
                    (0.07 * side, -0.10, 0.215),
                    (0.085 * side, -0.11, 0.17),
                ),
                radii=(0.007, 0.005),
                blend=0.005,
            )
        )
    out.append(Ellipsoid(op="subtract", radii=(0.065, 0.013, 0.07), translation=as_tuple(MOUTH_CENTRE), blend=0.008))
    return out


def _lion_teeth_and_tongue() -> list[EditBase]:
    """Four fangs (cones pointing down or up) and a tongue in the opened mouth."""
    tooth = dict(albedo=(0.85, 0.80, 0.68), roughness=0.3)
    out: list[EditBase] = [
        Ellipsoid(
            radii=(0.045, 0.012, 0.06),
            translation=as_tuple(MOUTH_CENTRE + (0, -0.012, -0.02)),
            blend=0.004,
            albedo=(0.45, 0.09, 0.09),
            roughness=0.3,
        ),
    ]
    for side in (1.0, -1.0):
        out.append(
            Cone(
                radius_bottom=0.0,
                radius_top=0.009,
                half_height=0.017,
                blend=0.002,
                translation=as_tuple(MOUTH_CENTRE + (0.032 * side, 0.002, 0.035)),
                **tooth,
            )
        )
        out.append(
            Cone(
                radius_bottom=0.008,
                radius_top=0.0,
                half_height=0.013,
                blend=0.002,
                translation=as_tuple(MOUTH_CENTRE + (0.036 * side, -0.008, 0.022)),
                **tooth,
            )
        )
    return out


def _lion_eyes() -> list[EditBase]:
    """Eyeballs in the sockets, torus lids around them, painted amber irises and black pupils."""
    out: list[EditBase] = []
    for c in EYE_CENTRES:
        side = np.sign(c[0])
        look = unit_vectors(np.array([0.3 * side, 0.05, 1.0]))
        ball = c - 0.026 * look
        out.append(
            Ellipsoid(
                radii=(0.026, 0.026, 0.026),
                translation=as_tuple(ball),
                blend=0.0,
                albedo=(0.8, 0.75, 0.6),
                roughness=0.1,
            )
        )
        out.append(
            Torus(
                major_radius=0.026,
                minor_radius=0.006,
                translation=as_tuple(ball + 0.014 * look),
                rotation=quat_y_to(look),
                blend=0.008,
                albedo=(0.12, 0.06, 0.03),
                roughness=0.6,
            )
        )
        front = ball + 0.026 * look
        out.append(
            Ellipsoid(
                op="paint",
                radii=(0.017, 0.017, 0.017),
                translation=as_tuple(front),
                blend=0.003,
                albedo=(0.65, 0.38, 0.05),
                roughness=0.05,
            )
        )
        out.append(
            Ellipsoid(
                op="paint",
                radii=(0.005, 0.011, 0.005),
                translation=as_tuple(front),
                blend=0.002,
                albedo=BLACK,
                roughness=0.05,
            )
        )
    return out


def _lion_brows() -> list[EditBase]:
    """Heavy brow ridges over the eyes (strokes) and the muzzle-bridge ridge."""
    out: list[EditBase] = []
    for side in (1.0, -1.0):
        out.append(
            Stroke(
                points=(
                    (0.02 * side, 0.10, 0.205),
                    (0.06 * side, 0.115, 0.20),
                    (0.10 * side, 0.115, 0.18),
                    (0.125 * side, 0.10, 0.14),
                ),
                radii=(0.016, 0.01),
                blend=0.02,
                albedo=tuple(FUR_TAN),
                roughness=0.75,
            )
        )
    out.append(
        Stroke(
            points=((0.0, 0.13, 0.17), (0.0, 0.09, 0.22), (0.0, 0.04, 0.26), (0.0, 0.01, 0.275)),
            radii=(0.02, 0.03),
            blend=0.025,
            albedo=tuple(FUR_TAN),
            roughness=0.75,
        )
    )
    return out


def _lion_whiskers(rng: np.random.Generator) -> list[EditBase]:
    """Whisker-spot rows on the pads (paint) and long thin whiskers (strokes) from some of them."""
    out: list[EditBase] = []
    dots, whiskers = [], []
    pad_r = np.array([0.06, 0.05, 0.06])
    for side in (1.0, -1.0):
        centre = np.array([0.05 * side, -0.055, 0.215])
        for row in range(3):
            for col in range(4):
                theta = math.radians(25 + 14 * col) * side  # around y from +z toward the side
                phi = math.radians(-15 + 14 * row)  # elevation
                u = np.array([math.sin(theta) * math.cos(phi), math.sin(phi), math.cos(theta) * math.cos(phi)])
                p = centre + pad_r * u
                n = unit_vectors(u / pad_r)
                dots.append(p)
                if col % 2 == 0 or row == 1:
                    length = 0.16 + 0.04 * rng.random()
                    out_dir = unit_vectors(
                        np.array([side * 1.0, -0.1 + 0.12 * (row - 1), 0.35]) + 0.1 * rng.normal(size=3)
                    )
                    whiskers.append(
                        [
                            p - 0.004 * n,
                            p + 0.35 * length * out_dir,
                            p + 0.7 * length * out_dir + (0, -0.01, 0),
                            p + length * out_dir + (0, -0.035, -0.01),
                        ]
                    )
    out += sphere_edits(
        np.array(dots), np.full(len(dots), 0.0045), op="paint", blend=0.002, albedo=BLACK, roughness=0.6
    )
    out += stroke_edits(
        np.array(whiskers),
        np.tile([0.0035, 0.002], (len(whiskers), 1)),
        op="add",
        blend=0.002,
        albedo=(0.85, 0.83, 0.80),
        roughness=0.4,
    )
    return out


def _lion_painted_markings() -> list[EditBase]:
    """Cream muzzle and chin, dark nose leather, dark lip line, tear marks, pale eyebrow spots."""
    out: list[EditBase] = [
        Ellipsoid(
            op="paint",
            radii=(0.11, 0.07, 0.08),
            translation=(0.0, -0.08, 0.22),
            blend=0.03,
            albedo=MUZZLE_CREAM,
            roughness=0.8,
        ),
        Ellipsoid(
            op="paint",
            radii=(0.045, 0.03, 0.04),
            translation=as_tuple(NOSE_TIP + (0, 0.002, 0)),
            blend=0.006,
            albedo=NOSE_DARK,
            roughness=0.35,
        ),
    ]
    for side in (1.0, -1.0):
        out.append(
            Stroke(
                op="paint",
                points=(
                    (0.0, -0.075, 0.26),
                    (0.04 * side, -0.095, 0.252),
                    (0.07 * side, -0.10, 0.217),
                    (0.086 * side, -0.11, 0.17),
                ),
                radii=(0.012, 0.008),
                blend=0.004,
                albedo=BLACK,
                roughness=0.5,
            )
        )
        out.append(
            Stroke(
                op="paint",
                points=(
                    (0.045 * side, 0.055, 0.205),
                    (0.038 * side, 0.035, 0.225),
                    (0.036 * side, 0.015, 0.245),
                    (0.035 * side, -0.005, 0.255),
                ),
                radii=(0.007, 0.004),
                blend=0.004,
                albedo=(0.12, 0.06, 0.03),
                roughness=0.7,
            )
        )
        out.append(
            Ellipsoid(
                op="paint",
                radii=(0.018, 0.012, 0.018),
                translation=(0.06 * side, 0.115, 0.19),
                blend=0.008,
                albedo=MUZZLE_CREAM,
                roughness=0.8,
            )
        )
    return out


def _blob_arrays(blobs: Sequence[_Blob]):
    centres = np.array([b.centre for b in blobs])
    radii = np.array([b.radii for b in blobs])
    rot = rotation_matrix(np.array([b.rotation for b in blobs]))
    return centres, radii, rot


def _inside_union(blobs: Sequence[_Blob], points: np.ndarray, shrink: float = 1.0) -> np.ndarray:
    """(M, K) normalised radius |R⁻¹(p - c) / radii| of each point in each blob (< 1 inside)."""
    centres, radii, rot = _blob_arrays(blobs)
    local = np.einsum("kji,mkj->mki", rot, points[:, None, :] - centres[None])
    return np.linalg.norm(local / (radii[None] * shrink), axis=-1)


def _sample_surface(
    blobs: Sequence[_Blob],
    n: int,
    rng: np.random.Generator,
    keep: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
):
    """``n`` points and outward normals on the surface of the union of ``blobs`` (area-weighted, vectorised).

    A candidate on blob k is kept when it lies outside every other blob and ``keep(points, normals)`` holds.
    """
    centres, radii, rot = _blob_arrays(blobs)
    a, b, c = radii.T
    p = 1.6
    area = ((a**p * b**p + a**p * c**p + b**p * c**p) / 3.0) ** (1.0 / p)  # Knud Thomsen's approximation
    weights = area / area.sum()
    got_p, got_n, total = [], [], 0
    while total < n:
        m = max(4 * (n - total), 256)
        k = rng.choice(len(blobs), size=m, p=weights)
        u = unit_vectors(rng.normal(size=(m, 3)))
        pts = centres[k] + np.einsum("mij,mj->mi", rot[k], radii[k] * u)
        nrm = unit_vectors(np.einsum("mij,mj->mi", rot[k], u / radii[k]))
        inside = _inside_union(blobs, pts)
        inside[np.arange(m), k] = np.inf
        ok = inside.min(axis=1) > 0.995
        if keep is not None:
            ok &= keep(pts, nrm)
        got_p.append(pts[ok])
        got_n.append(nrm[ok])
        total += int(ok.sum())
    return np.concatenate(got_p)[:n], np.concatenate(got_n)[:n]


def _far_from(points: np.ndarray, centres: np.ndarray, distance: float) -> np.ndarray:
    return np.linalg.norm(points[:, None, :] - centres[None], axis=-1).min(axis=1) > distance


def _mane_clump_curves(n: int, rng: np.random.Generator):
    """Bézier curves (n, 4, 3) and root radii of the mane's clumps: rooted on the mane mass, growing outward,
    drooping under gravity and curling at the tips; the face, ears and chin stay clear."""
    face = _lion_face_blobs()

    def keep(p, nrm):
        clear_face = _inside_union(face, p, shrink=1.08).min(axis=1) > 1.0
        return clear_face & _far_from(p, EAR_CENTRES, 0.075) & (nrm[:, 1] > -0.35)

    roots, normals = _sample_surface(_lion_mane_blobs(), n, rng, keep)
    forward = np.array([0.0, 0.0, 1.0])
    down = np.array([0.0, -1.0, 0.0])
    # Around the face the mane sweeps forward to frame it; at the back it falls down.
    rim = np.clip(1.0 - np.abs(normals[:, 2] + 0.2), 0.0, 1.0)[:, None]
    direction = unit_vectors(normals + 0.35 * rim * forward + 0.25 * down)
    length = (0.09 + 0.09 * rng.random(n))[:, None] * (1.0 + 0.4 * np.clip(-roots[:, 1:2], 0, 1))
    curl = unit_vectors(np.cross(direction, rng.normal(size=(n, 3)))) * (0.25 * length)
    p0 = roots - 0.02 * normals
    p1 = roots + 0.40 * length * direction + 0.3 * curl
    p2 = roots + 0.75 * length * direction + 0.25 * length * down - 0.2 * curl
    p3 = roots + 1.00 * length * direction + 0.45 * length * down + curl
    return np.stack([p0, p1, p2, p3], 1), length[:, 0]


def _mane_colours(curves: np.ndarray, rng: np.random.Generator, jitter: float) -> np.ndarray:
    """Gold near the face, dark toward the back and the tips, with per-strand variation."""
    tip = curves[:, 3]
    back = np.clip((0.05 - tip[:, 2]) / 0.4, 0.0, 1.0)[:, None]
    colour = MANE_GOLD * (1 - back) + MANE_DARK * back
    colour = colour * (1.0 + jitter * rng.normal(size=(len(curves), 1)))
    return np.clip(colour, 0.0, 1.0)


def _lion_mane_clumps(n: int, rng: np.random.Generator) -> list[EditBase]:
    """The mane: ``n`` thick tapered strokes (clumps)."""
    curves, length = _mane_clump_curves(n, rng)
    radii = np.stack([0.026 + 0.008 * rng.random(n), 0.008 + 0.004 * rng.random(n)], -1)
    return stroke_edits(curves, radii, op="add", blend=0.018, albedo=_mane_colours(curves, rng, 0.15), roughness=0.85)


def _lion_mane_strands(n: int, clumps: int, rng: np.random.Generator, clump_rng_seed: int) -> list[EditBase]:
    """Fine mane strands (refinement): each follows one of the clumps with an offset, thinner and a bit longer."""
    curves, length = _mane_clump_curves(clumps, np.random.default_rng(clump_rng_seed))
    which = rng.integers(0, clumps, size=n)
    base = curves[which]
    axis = unit_vectors(base[:, 3] - base[:, 0])
    offset = unit_vectors(np.cross(axis, rng.normal(size=(n, 3)))) * (0.022 * np.sqrt(rng.random(n)))[:, None]
    spread = np.array([0.6, 1.0, 1.3, 1.7])[None, :, None]
    pts = base + offset[:, None, :] * spread
    extend = (0.05 + 0.25 * rng.random(n))[:, None]
    pts[:, 3] += extend * (pts[:, 3] - pts[:, 2])
    pts[:, 2] += 0.5 * extend * (pts[:, 2] - pts[:, 1])
    radii = np.stack([0.0065 + 0.002 * rng.random(n), 0.0025 + 0.001 * rng.random(n)], -1)
    colour = _mane_colours(pts, rng, 0.22)
    return stroke_edits(pts, radii, op="add", blend=0.003, albedo=colour, roughness=0.85)


def _face_keep(p: np.ndarray, nrm: np.ndarray) -> np.ndarray:
    """Fur and paint stay off the eyes, nose, mouth and ears."""
    return (
        _far_from(p, EYE_CENTRES, 0.05)
        & _far_from(p, NOSE_TIP[None], 0.055)
        & _far_from(p, MOUTH_CENTRE[None] + (0, 0, 0.03), 0.06)
        & _far_from(p, EAR_CENTRES, 0.07)
    )


def _face_flow(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Fur direction on the face: away from the nose, swept back and down, in the tangent plane."""
    v = unit_vectors(points - NOSE_TIP) + np.array([0.0, -0.2, -0.5])
    v -= np.sum(v * normals, axis=-1, keepdims=True) * normals
    return unit_vectors(v)


def _lion_face_fur(n: int, rng: np.random.Generator, scale: float) -> list[EditBase]:
    """Short fur tufts lying on the face along the fur flow; ``scale`` sets tuft size (1: coarse, <1: fine)."""
    pts, nrm = _sample_surface(_lion_face_blobs(), n, rng, _face_keep)
    flow = unit_vectors(_face_flow(pts, nrm) + 0.25 * rng.normal(size=(n, 3)))
    length = scale * (0.028 + 0.02 * rng.random(n))[:, None]
    radii = np.stack([scale * (0.008 + 0.002 * rng.random(n)), np.full(n, max(0.0025, scale * 0.004))], -1)
    sink = 0.5 * radii[:, :1] * nrm  # the tuft's spine lies just under the skin: a low ridge, not a worm
    p0 = pts - 0.2 * length * nrm - sink
    p1 = pts + 0.35 * length * flow - sink
    p2 = pts + 0.70 * length * flow - sink
    p3 = pts + 1.00 * length * flow - 0.1 * length * nrm - sink
    curves = np.stack([p0, p1, p2, p3], 1)
    muzzle = np.clip(1.0 - np.linalg.norm((pts - (0.0, -0.08, 0.22)) / (0.11, 0.07, 0.09), axis=-1), 0, 1)[:, None]
    colour = FUR_TAN * (1 - muzzle) + np.array(MUZZLE_CREAM) * muzzle
    colour = np.clip(colour * (1.0 + 0.1 * rng.normal(size=(n, 1))), 0, 1)
    return stroke_edits(curves, radii, op="add", blend=0.004 * scale + 0.002, albedo=colour, roughness=0.8)


def _lion_fur_tint(n: int, rng: np.random.Generator, scale: float) -> list[EditBase]:
    """Paint dabs of fur-tint variation on the face (lighter and darker tans, soft edges)."""
    pts, nrm = _sample_surface(_lion_face_blobs(), n, rng, _face_keep)
    radius = scale * (0.018 + 0.02 * rng.random(n))
    tone = 1.0 + 0.25 * rng.normal(size=(n, 1))
    warm = np.array([1.0, 0.9, 0.75]) ** rng.normal(size=(n, 1))
    colour = np.clip(FUR_TAN * tone * warm, 0, 1)
    return dab_edits(pts, nrm, radius, 0.5, op="paint", blend=0.5 * radius, albedo=colour, roughness=0.8)


LION_SEED = 1_000
LION_BOX = ((-0.52, -0.60, -0.52), (0.52, 0.44, 0.36))  # about the bounds of either head (framing without a recount)
MANE_CLUMPS = 560


def _lion_edits(total: int, refined: bool) -> list[EditBase]:
    """The lion's edit list in fold order, padded by fur detail to exactly ``total`` edits."""
    base = [b.edit() for b in (*_lion_mane_blobs(), *_lion_face_blobs())]
    base += _lion_ears() + _lion_brows()
    carve = _lion_eye_sockets() + _lion_nose_and_mouth()
    features = _lion_eyes() + _lion_teeth_and_tongue() + _lion_whiskers(np.random.default_rng(LION_SEED + 1))
    markings = _lion_painted_markings()
    mane = _lion_mane_clumps(MANE_CLUMPS, np.random.default_rng(LION_SEED + 2))
    fixed = len(base) + len(carve) + len(features) + len(markings) + len(mane)
    room = total - fixed
    if refined:
        n_strands, n_fur = int(0.5 * room), int(0.28 * room)
        strands = _lion_mane_strands(n_strands, MANE_CLUMPS, np.random.default_rng(LION_SEED + 3), LION_SEED + 2)
        fur = _lion_face_fur(n_fur, np.random.default_rng(LION_SEED + 4), 0.55)
        tint = _lion_fur_tint(room - n_strands - n_fur, np.random.default_rng(LION_SEED + 5), 0.45)
    else:
        n_fur = int(0.55 * room)
        strands = []
        fur = _lion_face_fur(n_fur, np.random.default_rng(LION_SEED + 4), 1.0)
        tint = _lion_fur_tint(room - n_fur, np.random.default_rng(LION_SEED + 5), 1.0)
    # Fold order: masses, carving, eyes/teeth/whiskers, mane, fur, then paint on top.
    return [*base, *carve, *features, *mane, *strands, *fur, *tint, *markings]


def lion_model(name: str = "head_1k", total: int = 1_000, refined: bool = False, resolution: int = 384) -> Model:
    """A lion head of exactly ``total`` edits (``refined``: fine strands and tufts instead of coarse tufts)."""
    return make_model(name, _lion_edits(total, refined), resolution=resolution)

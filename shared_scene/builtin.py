"""Built-in scenes: deterministic procedural sculptures for tests, benchmarks and the demo.

Every sculpture is an ordered edit list produced from fixed seeds (``numpy.random.default_rng``), so a build
gives the same bits every call. The generators are split into one small function per sculpture part; each
returns a list of edits that the model builder concatenates in fold order (adds, then carving subtracts, then
details and paint).

Built-ins (``names()``):
  tiny       a dozen-edit critter: soft-blended ellipsoids, a stroke tail, a carved mouth, painted belly and eyes.
  head_1k    a lion head of ~1,000 edits: blended skull, carved eyes/nostrils/mouth, fangs, a mane of strokes.
  mech_10k   a hard-surface bipedal mech of ~10,000 edits: panels, grooves, vents, rivets, weapons, paint.
  head_50k   the same lion refined to ~50,000 edits: fine mane strands, fur tufts, paint dabs.
  instances  critters, rocks and a ground slab as instances, some moving.
  default    the demo: the lion bust on a pedestal over a ground slab; sun, spot, gradient sky, light fog.

Units are metres, y is up, sculptures face +z. Models above ~256 edits name a ``.npz`` sidecar
(``edits_file``) so that saving writes their edits beside the scene file.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from .primitives import (
    Biscuit,
    Cone,
    Cuboid,
    Cylinder,
    EditBase,
    Ellipsoid,
    Markoid,
    Pyramid,
    Stroke,
    Torus,
    TriangularPrism,
    rotation_matrix,
)
from .scene import Box as FogBox
from .scene import (
    Camera,
    Fog,
    GradientSky,
    Instance,
    Model,
    Motion,
    Scene,
    Spot,
    Sun,
)

__all__ = ["BUILTINS", "Builtin", "get", "names"]

SIDECAR_THRESHOLD = 256  # models with more edits than this are saved to a .npz sidecar
IDENTITY: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

Vec = tuple[float, float, float]
Quat = tuple[float, float, float, float]


# ----------------------------------------------------------------------------------------------------------------
# Small geometry helpers (quaternions are (w, x, y, z), as in the scene format)
# ----------------------------------------------------------------------------------------------------------------


def _quat_axis_angle(axis: Sequence[float], degrees: float) -> Quat:
    """Rotation by ``degrees`` about ``axis``."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    h = math.radians(degrees) / 2.0
    s = math.sin(h)
    return (math.cos(h), float(a[0] * s), float(a[1] * s), float(a[2] * s))


def _quat_mul(a: Quat, b: Quat) -> Quat:
    """Hamilton product ``a · b`` (apply b first, then a)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def _quats_y_to(directions: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions rotating +y onto each of the (N, 3) ``directions`` (vectorised)."""
    d = directions / np.linalg.norm(directions, axis=-1, keepdims=True)
    w = 1.0 + d[:, 1]
    q = np.stack([w, d[:, 2], np.zeros_like(w), -d[:, 0]], -1)  # axis y × d = (d_z, 0, -d_x)
    flip = w < 1e-9
    q[flip] = (0.0, 1.0, 0.0, 0.0)  # d = -y: half turn about x
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _quat_y_to(direction: Sequence[float]) -> Quat:
    """The unit quaternion rotating +y onto ``direction``."""
    return tuple(float(c) for c in _quats_y_to(np.asarray([direction], dtype=np.float64))[0])


def _tuple(v) -> Vec:
    return (float(v[0]), float(v[1]), float(v[2]))


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


# Turning +y onto each axis (cylinders, cones, pyramids and biscuits are built about y).
Y_TO_X = _quat_axis_angle((0, 0, 1), -90.0)
Y_TO_Z = _quat_axis_angle((1, 0, 0), 90.0)


def _spheres(centres: np.ndarray, radii: np.ndarray, *, op: str, blend, albedo, roughness) -> list[EditBase]:
    """Sphere edits from arrays: ``centres`` (N, 3), ``radii`` (N,), per-edit or shared blend/albedo/roughness."""
    n = len(centres)
    blend = np.broadcast_to(np.asarray(blend, dtype=np.float64), (n,)).tolist()
    albedo = np.broadcast_to(np.asarray(albedo, dtype=np.float64), (n, 3)).tolist()
    roughness = np.broadcast_to(np.asarray(roughness, dtype=np.float64), (n,)).tolist()
    out: list[EditBase] = []
    for c, r, b, a, g in zip(centres.tolist(), radii.tolist(), blend, albedo, roughness, strict=True):
        out.append(Ellipsoid(op=op, translation=c, radii=(r, r, r), blend=b, albedo=a, roughness=g))
    return out


def _dabs(centres, normals, radii, flatten, *, op, blend, albedo, roughness) -> list[EditBase]:
    """Ellipsoids flattened along the surface ``normals``: radii (r, flatten·r, r) with local y on the normal."""
    quats = _quats_y_to(normals).tolist()
    n = len(centres)
    blend = np.broadcast_to(np.asarray(blend, dtype=np.float64), (n,)).tolist()
    albedo = np.broadcast_to(np.asarray(albedo, dtype=np.float64), (n, 3)).tolist()
    roughness = np.broadcast_to(np.asarray(roughness, dtype=np.float64), (n,)).tolist()
    out: list[EditBase] = []
    for c, q, r, b, a, g in zip(centres.tolist(), quats, radii.tolist(), blend, albedo, roughness, strict=True):
        out.append(
            Ellipsoid(op=op, translation=c, rotation=q, radii=(r, flatten * r, r), blend=b, albedo=a, roughness=g)
        )
    return out


def _strokes(points: np.ndarray, radii: np.ndarray, *, op: str, blend, albedo, roughness) -> list[EditBase]:
    """Stroke edits from arrays: ``points`` (N, 4, 3) Bézier control points, ``radii`` (N, 2)."""
    n = len(points)
    blend = np.broadcast_to(np.asarray(blend, dtype=np.float64), (n,)).tolist()
    albedo = np.broadcast_to(np.asarray(albedo, dtype=np.float64), (n, 3)).tolist()
    roughness = np.broadcast_to(np.asarray(roughness, dtype=np.float64), (n,)).tolist()
    out: list[EditBase] = []
    for p, r, b, a, g in zip(points.tolist(), radii.tolist(), blend, albedo, roughness, strict=True):
        out.append(Stroke(op=op, points=p, radii=r, blend=b, albedo=a, roughness=g))
    return out


def _model(name: str, edits: Sequence[EditBase], resolution: int) -> Model:
    """A model with ``resolution``; edits beyond SIDECAR_THRESHOLD go to ``{name}.npz`` when saved."""
    sidecar = f"{name}.npz" if len(edits) > SIDECAR_THRESHOLD else None
    return Model(name=name, edits=tuple(edits), edits_file=sidecar, resolution=resolution)


def _framing_camera(
    model: Model,
    *,
    yaw: float = 30.0,
    pitch: float = 12.0,
    fov_y: float = 35.0,
    margin: float = 0.9,
    resolution=(640, 360),
    box=None,
) -> Camera:
    """A pinhole camera looking at ``box`` (default: the model's bounds) from (yaw, pitch) degrees, all in view."""
    lo, hi = (np.asarray(c, dtype=np.float64) for c in (model.bounds() if box is None else box))
    centre = (lo + hi) / 2.0
    radius = float(np.linalg.norm(hi - lo)) / 2.0
    distance = margin * radius / math.sin(math.radians(fov_y) / 2.0)
    y, p = math.radians(yaw), math.radians(pitch)
    direction = np.array([math.sin(y) * math.cos(p), math.sin(p), math.cos(y) * math.cos(p)])
    return Camera(
        position=_tuple(centre + distance * direction),
        target=_tuple(centre),
        fov_y=fov_y,
        resolution=resolution,
        far_clip=max(100.0, 10 * distance),
    )


def _studio_lights() -> tuple:
    """A warm key sun from the upper left front."""
    return (Sun(direction=(-0.5, -0.8, -0.6), irradiance=3.0, colour=(1.0, 0.95, 0.88)),)


def _single_model_scene(model: Model, **camera) -> Scene:
    """One model, one instance at the origin, a framing camera, a sun and a gradient sky."""
    return Scene(
        models=(model,),
        instances=(Instance(model=model.name),),
        camera=_framing_camera(model, **camera),
        lights=_studio_lights(),
        environment=GradientSky(),
    )


# ----------------------------------------------------------------------------------------------------------------
# tiny: a small critter
# ----------------------------------------------------------------------------------------------------------------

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
            rotation=_quat_axis_angle((0, 0, 1), -20.0),
            blend=0.02,
            **fur,
        ),
        Ellipsoid(
            radii=(0.025, 0.055, 0.015),
            translation=(-0.05, 0.37, 0.08),
            rotation=_quat_axis_angle((0, 0, 1), 20.0),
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
    return _model(name, [*_critter_body(), *_critter_tail(), *_critter_face()], resolution=64)


# ----------------------------------------------------------------------------------------------------------------
# The lion head (head_1k, head_50k)
# ----------------------------------------------------------------------------------------------------------------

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


def _lion_face_blobs() -> list[_Blob]:
    """Skull, brow mass, cheeks, muzzle, whisker pads, chin and jaw of the face."""
    tilt = _quat_axis_angle((1, 0, 0), 12.0)  # the muzzle bridge slopes down to the nose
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
        _Blob((0.0, -0.145, 0.165), (0.06, 0.04, 0.06), blend=0.03, albedo=MUZZLE_CREAM),  # chin
        _Blob((0.0, -0.11, 0.06), (0.13, 0.08, 0.14), blend=0.05),  # lower jaw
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
        q = _quat_mul(_quat_axis_angle((0, 0, 1), -25.0 * side), _quat_axis_angle((1, 0, 0), -10.0))
        out.append(
            Ellipsoid(
                radii=(0.055, 0.06, 0.025),
                translation=_tuple(c),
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
                translation=_tuple(c + (0, -0.005, 0.022)),
                rotation=q,
                blend=0.01,
            )
        )
        out.append(
            Ellipsoid(
                op="paint",
                radii=(0.03, 0.035, 0.03),
                translation=_tuple(c + (0, -0.005, 0.015)),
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
            translation=_tuple(c),
            blend=0.012,
            rotation=_quat_axis_angle((0, 0, 1), -12.0 * np.sign(c[0])),
        )
        for c in EYE_CENTRES
    ]


def _lion_nose_and_mouth() -> list[EditBase]:
    """Nose pad (a downward triangular prism), nostrils, philtrum, mouth line and the slightly open mouth."""
    down = _quat_mul(_quat_axis_angle((0, 0, 1), 180.0), _quat_axis_angle((1, 0, 0), -20.0))
    out: list[EditBase] = [
        TriangularPrism(
            half_width=0.042,
            height=0.042,
            half_depth=0.022,
            translation=_tuple(NOSE_TIP - (0, 0, 0.02)),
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
                translation=_tuple(NOSE_TIP + (0.018 * side, -0.012, 0.004)),
                rotation=_quat_axis_angle((0, 0, 1), 25.0 * side),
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
    out.append(Ellipsoid(op="subtract", radii=(0.065, 0.013, 0.07), translation=_tuple(MOUTH_CENTRE), blend=0.008))
    return out


def _lion_teeth_and_tongue() -> list[EditBase]:
    """Four fangs (cones pointing down or up) and a tongue in the opened mouth."""
    tooth = dict(albedo=(0.85, 0.80, 0.68), roughness=0.3)
    out: list[EditBase] = [
        Ellipsoid(
            radii=(0.045, 0.012, 0.06),
            translation=_tuple(MOUTH_CENTRE + (0, -0.012, -0.02)),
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
                translation=_tuple(MOUTH_CENTRE + (0.032 * side, 0.002, 0.035)),
                **tooth,
            )
        )
        out.append(
            Cone(
                radius_bottom=0.008,
                radius_top=0.0,
                half_height=0.013,
                blend=0.002,
                translation=_tuple(MOUTH_CENTRE + (0.036 * side, -0.008, 0.022)),
                **tooth,
            )
        )
    return out


def _lion_eyes() -> list[EditBase]:
    """Eyeballs in the sockets, torus lids around them, painted amber irises and black pupils."""
    out: list[EditBase] = []
    for c in EYE_CENTRES:
        side = np.sign(c[0])
        look = _unit(np.array([0.3 * side, 0.05, 1.0]))
        ball = c - 0.026 * look
        out.append(
            Ellipsoid(
                radii=(0.026, 0.026, 0.026), translation=_tuple(ball), blend=0.0, albedo=(0.8, 0.75, 0.6), roughness=0.1
            )
        )
        out.append(
            Torus(
                major_radius=0.026,
                minor_radius=0.006,
                translation=_tuple(ball + 0.014 * look),
                rotation=_quat_y_to(look),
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
                translation=_tuple(front),
                blend=0.003,
                albedo=(0.65, 0.38, 0.05),
                roughness=0.05,
            )
        )
        out.append(
            Ellipsoid(
                op="paint",
                radii=(0.005, 0.011, 0.005),
                translation=_tuple(front),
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
                n = _unit(u / pad_r)
                dots.append(p)
                if col % 2 == 0 or row == 1:
                    length = 0.16 + 0.04 * rng.random()
                    out_dir = _unit(np.array([side * 1.0, -0.1 + 0.12 * (row - 1), 0.35]) + 0.1 * rng.normal(size=3))
                    whiskers.append(
                        [
                            p - 0.004 * n,
                            p + 0.35 * length * out_dir,
                            p + 0.7 * length * out_dir + (0, -0.01, 0),
                            p + length * out_dir + (0, -0.035, -0.01),
                        ]
                    )
    out += _spheres(np.array(dots), np.full(len(dots), 0.0045), op="paint", blend=0.002, albedo=BLACK, roughness=0.6)
    out += _strokes(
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
            translation=_tuple(NOSE_TIP + (0, 0.002, 0)),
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
        u = _unit(rng.normal(size=(m, 3)))
        pts = centres[k] + np.einsum("mij,mj->mi", rot[k], radii[k] * u)
        nrm = _unit(np.einsum("mij,mj->mi", rot[k], u / radii[k]))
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
    direction = _unit(normals + 0.35 * rim * forward + 0.25 * down)
    length = (0.09 + 0.09 * rng.random(n))[:, None] * (1.0 + 0.4 * np.clip(-roots[:, 1:2], 0, 1))
    curl = _unit(np.cross(direction, rng.normal(size=(n, 3)))) * (0.25 * length)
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
    return _strokes(curves, radii, op="add", blend=0.018, albedo=_mane_colours(curves, rng, 0.15), roughness=0.85)


def _lion_mane_strands(n: int, clumps: int, rng: np.random.Generator, clump_rng_seed: int) -> list[EditBase]:
    """Fine mane strands (refinement): each follows one of the clumps with an offset, thinner and a bit longer."""
    curves, length = _mane_clump_curves(clumps, np.random.default_rng(clump_rng_seed))
    which = rng.integers(0, clumps, size=n)
    base = curves[which]
    axis = _unit(base[:, 3] - base[:, 0])
    offset = _unit(np.cross(axis, rng.normal(size=(n, 3)))) * (0.022 * np.sqrt(rng.random(n)))[:, None]
    spread = np.array([0.6, 1.0, 1.3, 1.7])[None, :, None]
    pts = base + offset[:, None, :] * spread
    extend = (0.05 + 0.25 * rng.random(n))[:, None]
    pts[:, 3] += extend * (pts[:, 3] - pts[:, 2])
    pts[:, 2] += 0.5 * extend * (pts[:, 2] - pts[:, 1])
    radii = np.stack([0.0065 + 0.002 * rng.random(n), 0.0025 + 0.001 * rng.random(n)], -1)
    colour = _mane_colours(pts, rng, 0.22)
    return _strokes(pts, radii, op="add", blend=0.003, albedo=colour, roughness=0.85)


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
    v = _unit(points - NOSE_TIP) + np.array([0.0, -0.2, -0.5])
    v -= np.sum(v * normals, axis=-1, keepdims=True) * normals
    return _unit(v)


def _lion_face_fur(n: int, rng: np.random.Generator, scale: float) -> list[EditBase]:
    """Short fur tufts lying on the face along the fur flow; ``scale`` sets tuft size (1: coarse, <1: fine)."""
    pts, nrm = _sample_surface(_lion_face_blobs(), n, rng, _face_keep)
    flow = _unit(_face_flow(pts, nrm) + 0.25 * rng.normal(size=(n, 3)))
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
    return _strokes(curves, radii, op="add", blend=0.004 * scale + 0.002, albedo=colour, roughness=0.8)


def _lion_fur_tint(n: int, rng: np.random.Generator, scale: float) -> list[EditBase]:
    """Paint dabs of fur-tint variation on the face (lighter and darker tans, soft edges)."""
    pts, nrm = _sample_surface(_lion_face_blobs(), n, rng, _face_keep)
    radius = scale * (0.018 + 0.02 * rng.random(n))
    tone = 1.0 + 0.25 * rng.normal(size=(n, 1))
    warm = np.array([1.0, 0.9, 0.75]) ** rng.normal(size=(n, 1))
    colour = np.clip(FUR_TAN * tone * warm, 0, 1)
    return _dabs(pts, nrm, radius, 0.5, op="paint", blend=0.5 * radius, albedo=colour, roughness=0.8)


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
    return _model(name, _lion_edits(total, refined), resolution=resolution)


# ----------------------------------------------------------------------------------------------------------------
# mech_10k: a hard-surface bipedal mech
# ----------------------------------------------------------------------------------------------------------------

ARMOUR = (0.30, 0.33, 0.28)
ARMOUR_DARK = (0.16, 0.17, 0.15)
JOINT = (0.08, 0.08, 0.085)
ACCENT = (0.75, 0.28, 0.04)
HAZARD_YELLOW = (0.80, 0.60, 0.02)
GLASS = (0.02, 0.05, 0.10)
STEEL = (0.55, 0.55, 0.57)


@dataclass(frozen=True)
class _Frame:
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
        return _quat_mul(self.rotation, q)


@dataclass(frozen=True)
class _Panel:
    """A cuboid armour part kept for greebling: its frame, half extents, rounding and which faces show."""

    frame: _Frame
    half: Vec
    rounding: float
    faces: str  # e.g. "+x-x+z" : faces to detail


_AXES = {"x": 0, "y": 1, "z": 2}


class _MechParts:
    """Accumulates the mech's edits in fold order: structure first, greebles and paint after."""

    def __init__(self, seed: int):
        self.rng = np.random.default_rng(seed)
        self.structure: list[EditBase] = []
        self.detail: list[EditBase] = []
        self.paint: list[EditBase] = []
        self.panels: list[_Panel] = []
        self.joints: list[tuple[_Frame, float, float]] = []  # cylinders (frame, radius, half_height) for bolts

    def box(self, origin, half, rounding=0.02, rotation=IDENTITY, albedo=ARMOUR, faces="", roughness=0.45):
        frame = _Frame(tuple(origin), rotation)
        self.structure.append(
            Cuboid(
                half_extents=tuple(half),
                rounding=rounding,
                translation=tuple(origin),
                rotation=rotation,
                albedo=albedo,
                roughness=roughness,
            )
        )
        if faces:
            self.panels.append(_Panel(frame, tuple(half), rounding, faces))
        return frame

    def cylinder(self, origin, radius, half_height, rotation=IDENTITY, albedo=JOINT, rounding=0.01, bolts=True):
        frame = _Frame(tuple(origin), rotation)
        self.structure.append(
            Cylinder(
                radius=radius,
                half_height=half_height,
                rounding=min(rounding, radius),
                translation=tuple(origin),
                rotation=rotation,
                albedo=albedo,
                roughness=0.35,
            )
        )
        if bolts:
            self.joints.append((frame, radius, half_height))
        return frame


def _mech_legs(m: _MechParts) -> None:
    """Feet with toe wedges and heel spurs, ankles, shins with pistons, knees with spiked caps, thighs, hips."""
    for s in (1.0, -1.0):
        x = 0.32 * s
        m.box((x, 0.07, 0.05), (0.13, 0.07, 0.24), rounding=0.03, albedo=ARMOUR_DARK, faces="+x-x+y+z-z")
        wedge = _quat_axis_angle((0, 1, 0), 90.0)  # the triangle stands in the yz plane: a toe ridge
        m.structure.append(
            TriangularPrism(
                half_width=0.07,
                height=0.10,
                half_depth=0.12,
                rotation=wedge,
                translation=(x, 0.05, 0.31),
                albedo=ARMOUR_DARK,
                roughness=0.45,
            )
        )
        m.structure.append(
            Pyramid(
                half_base=0.05,
                height=0.09,
                translation=(x, 0.06, -0.18),
                rotation=_quat_axis_angle((1, 0, 0), -120.0),
                albedo=STEEL,
                roughness=0.3,
            )
        )
        m.cylinder((x, 0.18, 0.0), 0.075, 0.10, rotation=Y_TO_X)
        lean = _quat_axis_angle((1, 0, 0), -8.0)
        m.box((x, 0.46, -0.02), (0.09, 0.26, 0.11), rotation=lean, faces="+x-x+z-z")
        m.cylinder((x, 0.44, -0.16), 0.03, 0.2, rotation=lean, albedo=STEEL, bolts=False)  # piston
        m.cylinder((x, 0.74, 0.02), 0.10, 0.11, rotation=Y_TO_X)
        m.structure.append(
            Pyramid(
                half_base=0.07, height=0.09, translation=(x, 0.74, 0.08), rotation=Y_TO_Z, albedo=ARMOUR, roughness=0.45
            )
        )
        m.box((x, 0.98, -0.03), (0.10, 0.22, 0.12), rotation=_quat_axis_angle((1, 0, 0), 10.0), faces="+x-x+z")
        m.cylinder((0.27 * s, 1.20, 0.0), 0.11, 0.08, rotation=Y_TO_X)


def _mech_torso(m: _MechParts) -> None:
    """Pelvis, waist, armoured torso with a chest keel, a markoid cockpit canopy and a sensor head."""
    m.box((0.0, 1.22, 0.0), (0.22, 0.09, 0.15), faces="+z-z+x-x")
    m.cylinder((0.0, 1.33, 0.0), 0.15, 0.06)
    m.box((0.0, 1.60, 0.0), (0.36, 0.24, 0.28), rounding=0.04, faces="+x-x+y+z-z")
    m.structure.append(
        TriangularPrism(
            half_width=0.30,
            height=0.16,
            half_depth=0.18,
            rotation=Y_TO_Z,
            translation=(0.0, 1.56, 0.30),
            albedo=ARMOUR,
            roughness=0.45,
        )
    )
    m.structure.append(
        Markoid(
            radii=(0.15, 0.08, 0.10),
            powers=(4.0, 3.0, 4.0),
            translation=(0.0, 1.74, 0.27),
            albedo=GLASS,
            roughness=0.05,
        )
    )
    m.box((0.0, 1.92, 0.04), (0.12, 0.07, 0.12), faces="+x-x+z")
    m.cylinder((0.0, 1.85, 0.04), 0.06, 0.03)  # neck
    m.detail.append(Cuboid(op="subtract", half_extents=(0.09, 0.012, 0.03), translation=(0.0, 1.93, 0.16), blend=0.0))
    m.detail.append(
        Cylinder(
            radius=0.018,
            half_height=0.03,
            rotation=Y_TO_Z,
            translation=(0.05, 1.93, 0.14),
            albedo=(0.9, 0.05, 0.02),
            roughness=0.05,
        )
    )


def _mech_arms(m: _MechParts) -> None:
    """Superellipsoid pauldrons, shoulder joints, upper arms, elbows and forward-pointing forearms."""
    for s in (1.0, -1.0):
        x = 0.56 * s
        m.cylinder((0.42 * s, 1.72, 0.0), 0.10, 0.07, rotation=Y_TO_X)
        m.structure.append(
            Markoid(
                radii=(0.16, 0.12, 0.20),
                powers=(6.0, 4.0, 6.0),
                translation=(x, 1.80, 0.0),
                rotation=_quat_axis_angle((0, 0, 1), -15.0 * s),
                albedo=ARMOUR,
                roughness=0.45,
            )
        )
        m.box((x, 1.50, 0.0), (0.08, 0.17, 0.09), faces="+x-x+z-z")
        m.cylinder((x, 1.31, 0.02), 0.08, 0.09, rotation=Y_TO_X)
        m.box((x, 1.20, 0.16), (0.09, 0.09, 0.20), faces="+x-x+y-y")


def _mech_guns(m: _MechParts) -> None:
    """Arm cannons: barrels with bores, torus bands, cone muzzle brakes and cooling holes."""
    for s in (1.0, -1.0):
        x = 0.56 * s
        m.cylinder((x, 1.12, 0.50), 0.045, 0.20, rotation=Y_TO_Z, albedo=JOINT, rounding=0.005, bolts=False)
        m.structure.append(
            Cone(
                radius_bottom=0.065,
                radius_top=0.05,
                half_height=0.04,
                rotation=Y_TO_Z,
                translation=(x, 1.12, 0.72),
                albedo=JOINT,
                roughness=0.35,
            )
        )
        m.detail.append(
            Cylinder(op="subtract", radius=0.024, half_height=0.3, rotation=Y_TO_Z, translation=(x, 1.12, 0.60))
        )
        for i in range(4):
            m.detail.append(
                Torus(
                    major_radius=0.047,
                    minor_radius=0.008,
                    rotation=Y_TO_Z,
                    translation=(x, 1.12, 0.34 + 0.07 * i),
                    albedo=STEEL,
                    roughness=0.3,
                )
            )
        for i in range(3):  # cross holes through the muzzle brake
            m.detail.append(
                Cylinder(
                    op="subtract",
                    radius=0.008,
                    half_height=0.09,
                    rotation=Y_TO_X,
                    translation=(x, 1.12, 0.70 + 0.025 * i),
                )
            )


def _mech_back(m: _MechParts) -> None:
    """Backpack with two thruster nozzles (hollow cones), missile pods with tube grids and warheads, antenna."""
    m.box((0.0, 1.62, -0.36), (0.26, 0.20, 0.10), faces="+x-x-z+y")
    for s in (1.0, -1.0):
        centre = (0.14 * s, 1.36, -0.40)
        m.structure.append(
            Cone(radius_bottom=0.09, radius_top=0.05, half_height=0.08, translation=centre, albedo=JOINT, roughness=0.3)
        )
        m.detail.append(
            Cone(
                op="subtract",
                radius_bottom=0.075,
                radius_top=0.03,
                half_height=0.08,
                translation=(centre[0], centre[1] - 0.02, centre[2]),
            )
        )
        pod = m.box((0.5 * s, 2.02, -0.06), (0.12, 0.08, 0.14), albedo=ARMOUR_DARK, faces="+x-x+y-z")
        for i in range(3):
            for j in range(2):
                tube = (-0.07 + 0.07 * i, -0.03 + 0.06 * j, 0.14)
                m.detail.append(
                    Cylinder(
                        op="subtract",
                        radius=0.022,
                        half_height=0.06,
                        rotation=pod.turn(Y_TO_Z),
                        translation=pod.point(tube),
                    )
                )
                m.detail.append(
                    Cone(
                        radius_bottom=0.018,
                        radius_top=0.0,
                        half_height=0.02,
                        rotation=pod.turn(Y_TO_Z),
                        translation=pod.point((tube[0], tube[1], 0.10)),
                        albedo=ACCENT,
                        roughness=0.4,
                    )
                )
    m.cylinder((0.2, 2.05, -0.38), 0.008, 0.18, albedo=STEEL, bolts=False)
    m.detail.append(Biscuit(radius=0.03, half_thickness=0.01, translation=(0.2, 1.86, -0.38), albedo=JOINT))
    m.detail.append(
        Cone(
            radius_bottom=0.015,
            radius_top=0.0,
            half_height=0.03,
            translation=(0.2, 2.25, -0.38),
            albedo=(0.9, 0.05, 0.02),
            roughness=0.2,
        )
    )


@dataclass(frozen=True)
class _Face:
    """One face of a cuboid part, with 2D coordinates (u, v) on it and the outward normal ``axis``/``sign``."""

    frame: _Frame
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
        return self.frame.turn(_quat_y_to(self.normal))

    @functools.cached_property
    def along_u(self) -> Quat:
        """Rotation taking +y onto the face's u direction (for pipes lying on the face)."""
        d = np.zeros(3)
        d[self.u] = 1.0
        return self.frame.turn(_quat_y_to(d))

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


def _rivet(face: _Face, pu, pv, height=0.0, radius=0.009) -> Biscuit:
    return Biscuit(
        radius=radius,
        half_thickness=radius / 2,
        translation=face.at(pu, pv, height),
        rotation=face.out,
        albedo=STEEL,
        roughness=0.3,
    )


def _face_grooves(face: _Face, hu, hv, nu, nv) -> list[EditBase]:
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


def _face_rivets(face: _Face, hu, hv, spacing) -> list[EditBase]:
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


def _accent(face, rng, cu, cv, eu, ev) -> list[EditBase]:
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


def _hazard(face, rng, cu, cv, eu, ev) -> list[EditBase]:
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
    spin = face.frame.turn(_quat_axis_angle(face.normal, 45.0))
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


_PANEL_FEATURES = (_vent, _hatch, _pipe, _studs, _kitbash, _engraving, _accent, _hazard, _trim)
_FEATURE_ODDS = (0.16, 0.14, 0.08, 0.09, 0.16, 0.09, 0.08, 0.06, 0.14)
_FEATURE_CDF = np.cumsum(_FEATURE_ODDS)[:-1] / np.sum(_FEATURE_ODDS)


def _mech_armour_plates(m: _MechParts) -> None:
    """Add-on armour: hip skirt plates, shin guards, thigh and torso side plates, back fuel tanks, a searchlight
    and two hoses from the backpack to the arms."""

    def tilt(axis, deg):
        return _quat_axis_angle(axis, deg)

    m.box((0.0, 1.12, 0.18), (0.18, 0.10, 0.02), rotation=tilt((1, 0, 0), -12.0), faces="+z")
    m.box((0.0, 1.12, -0.18), (0.18, 0.10, 0.02), rotation=tilt((1, 0, 0), 12.0), faces="-z")
    for s in (1.0, -1.0):
        out = "+x" if s > 0 else "-x"
        m.box((0.25 * s, 1.12, 0.0), (0.02, 0.10, 0.13), rotation=tilt((0, 0, 1), 12.0 * s), faces=out)
        m.box(
            (0.32 * s, 0.50, 0.11), (0.08, 0.18, 0.025), rotation=tilt((1, 0, 0), -8.0), faces="+z", albedo=ARMOUR_DARK
        )
        m.box((0.42 * s, 0.98, -0.03), (0.02, 0.16, 0.10), faces=out)
        m.box((0.38 * s, 1.55, 0.0), (0.03, 0.18, 0.22), faces=out + "+z")
        tank = m.cylinder((0.33 * s, 1.62, -0.40), 0.06, 0.16, albedo=STEEL, rounding=0.03, bolts=False)
        for k in (-1, 0, 1):
            m.detail.append(
                Torus(
                    major_radius=0.061,
                    minor_radius=0.007,
                    translation=tank.point((0, 0.1 * k, 0)),
                    albedo=JOINT,
                    roughness=0.35,
                )
            )
    light = m.cylinder((0.26, 1.88, 0.20), 0.035, 0.04, rotation=Y_TO_Z, albedo=JOINT, bolts=False)
    m.detail.append(
        Biscuit(
            radius=0.03,
            half_thickness=0.008,
            translation=light.point((0.0, 0.04, 0.0)),
            rotation=Y_TO_Z,
            albedo=(0.95, 0.95, 0.85),
            roughness=0.05,
        )
    )


def _bezier(points: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points and unit tangents of the cubic Bézier ``points`` (4, 3) at parameters ``t`` (N,)."""
    p0, p1, p2, p3 = np.asarray(points, dtype=np.float64)
    t = t[:, None]
    s = 1.0 - t
    pos = s**3 * p0 + 3 * s * s * t * p1 + 3 * s * t * t * p2 + t**3 * p3
    tan = 3 * s * s * (p1 - p0) + 6 * s * t * (p2 - p1) + 3 * t * t * (p3 - p2)
    return pos, _unit(tan)


def _mech_conduits(m: _MechParts) -> None:
    """Ribbed conduits (a core stroke wrapped in torus rings) from the backpack to the hips and arms, and
    ammunition belts (cylinder cases with cone tips) feeding the arm cannons."""
    for s in (1.0, -1.0):
        for ctrl in (
            ((0.18 * s, 1.45, -0.30), (0.26 * s, 1.30, -0.32), (0.30 * s, 1.25, -0.18), (0.27 * s, 1.22, -0.08)),
            ((0.24 * s, 1.50, -0.30), (0.40 * s, 1.40, -0.30), (0.50 * s, 1.30, -0.15), (0.56 * s, 1.20, -0.04)),
        ):
            ctrl = np.array(ctrl)
            m.structure.append(Stroke(points=_tuple_points(ctrl), radii=(0.013, 0.013), albedo=JOINT, roughness=0.6))
            pos, tan = _bezier(ctrl, np.linspace(0.04, 0.96, 28))
            for q, c in zip(_quats_y_to(tan).tolist(), pos.tolist(), strict=True):
                m.detail.append(
                    Torus(
                        major_radius=0.014,
                        minor_radius=0.0045,
                        translation=c,
                        rotation=q,
                        albedo=ARMOUR_DARK,
                        roughness=0.5,
                    )
                )
        belt = np.array(
            ((0.30 * s, 1.40, -0.25), (0.48 * s, 1.30, -0.22), (0.62 * s, 1.12, -0.10), (0.60 * s, 1.10, 0.06))
        )
        pos, tan = _bezier(belt, np.linspace(0.02, 0.98, 30))
        side = _unit(np.cross(tan, np.array([0.0, 1.0, 0.0])) + 1e-9)
        for q, c in zip(_quats_y_to(side).tolist(), pos.tolist(), strict=True):
            m.detail.append(
                Cylinder(
                    radius=0.008,
                    half_height=0.018,
                    rounding=0.002,
                    translation=c,
                    rotation=q,
                    albedo=(0.7, 0.5, 0.15),
                    roughness=0.25,
                )
            )
            tip = np.add(c, 0.026 * np.asarray(_quat_y_axis(q)))
            m.detail.append(
                Cone(
                    radius_bottom=0.008,
                    radius_top=0.0,
                    half_height=0.008,
                    translation=_tuple(tip),
                    rotation=q,
                    albedo=(0.6, 0.35, 0.12),
                    roughness=0.25,
                )
            )


def _quat_y_axis(q: Sequence[float]) -> Vec:
    """Where the unit quaternion ``q`` sends +y."""
    w, x, y, z = q
    return (2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x))


def _tuple_points(ctrl: np.ndarray):
    return tuple(_tuple(p) for p in ctrl)


def _mech_radiator_and_hands(m: _MechParts) -> None:
    """Cooling fins on the backpack and three-fingered claws under the cannons (knuckle cylinders, phalanges)."""
    for k in range(16):
        m.detail.append(
            Cuboid(
                half_extents=(0.004, 0.07, 0.035),
                translation=(-0.15 + 0.02 * k, 1.72, -0.48),
                albedo=STEEL,
                roughness=0.35,
            )
        )
    for s in (1.0, -1.0):
        wrist = _Frame((0.56 * s, 1.08, 0.26))
        m.structure.append(
            Cuboid(
                half_extents=(0.06, 0.03, 0.05),
                rounding=0.01,
                translation=wrist.origin,
                albedo=ARMOUR_DARK,
                roughness=0.45,
            )
        )
        for f in range(3):
            base = np.array([-0.035 + 0.035 * f, -0.03, 0.03])
            for seg in range(3):
                a = math.radians(30.0 + 25.0 * seg)
                d = np.array([0.0, -math.cos(a), math.sin(a)])
                m.structure.append(
                    Cylinder(
                        radius=0.012,
                        half_height=0.013,
                        translation=wrist.point(base),
                        rotation=wrist.turn(Y_TO_X),
                        albedo=JOINT,
                        roughness=0.35,
                    )
                )
                m.structure.append(
                    Cuboid(
                        half_extents=(0.011, 0.02, 0.011),
                        rounding=0.004,
                        translation=wrist.point(base + 0.022 * d),
                        rotation=wrist.turn(_quat_y_to(d)),
                        albedo=ARMOUR,
                        roughness=0.45,
                    )
                )
                base = base + 0.042 * d


def _greeble_face(m: _MechParts, panel: _Panel, axis: int, sign: float, spacing: float) -> None:
    """Detail one face of a cuboid part: panel grooves, rivet rows, and one or two features per panel."""
    rng = m.rng
    u, v = [a for a in range(3) if a != axis]
    face = _Face(panel.frame, axis, sign, u, v, sign * panel.half[axis])
    inset = panel.rounding + 0.012
    hu, hv = panel.half[u] - inset, panel.half[v] - inset
    if hu < 0.02 or hv < 0.02:
        return
    nu = max(1, round(2 * hu / (0.06 + 0.04 * rng.random())))
    nv = max(1, round(2 * hv / (0.06 + 0.04 * rng.random())))
    m.detail += _face_grooves(face, hu, hv, nu, nv)
    m.detail += _face_rivets(face, hu, hv, spacing)
    pu_half, pv_half = hu / nu, hv / nv
    for i in range(nu):
        for j in range(nv):
            cu, cv = -hu + (2 * i + 1) * pu_half, -hv + (2 * j + 1) * pv_half
            eu, ev = pu_half - 0.015, pv_half - 0.015
            if eu < 0.015 or ev < 0.015:
                continue
            for _ in range(int(rng.integers(1, 5))):
                feature = _PANEL_FEATURES[int(np.searchsorted(_FEATURE_CDF, rng.random()))]
                target = m.paint if feature in (_accent, _hazard) else m.detail
                target += feature(face, rng, cu, cv, eu, ev)


def _mech_greebles(m: _MechParts, spacing: float) -> None:
    """Greebles on every listed face of every armour part, and bolt rings on the joint cylinders."""
    for panel in m.panels:
        for k in range(0, len(panel.faces), 2):
            sign = 1.0 if panel.faces[k] == "+" else -1.0
            _greeble_face(m, panel, _AXES[panel.faces[k + 1]], sign, spacing)
    for frame, radius, hh in m.joints:
        bolts = max(6, int(2 * math.pi * radius * 0.75 / (spacing * 1.2)))
        for cap in (1.0, -1.0):
            for k in range(bolts):
                a = 2 * math.pi * k / bolts
                p = (0.75 * radius * math.cos(a), cap * hh, 0.75 * radius * math.sin(a))
                m.detail.append(
                    Biscuit(
                        radius=0.01,
                        half_thickness=0.005,
                        translation=frame.point(p),
                        rotation=frame.rotation,
                        albedo=STEEL,
                        roughness=0.3,
                    )
                )
            m.detail.append(
                Cylinder(
                    op="subtract",
                    radius=0.35 * radius,
                    half_height=0.006,
                    rounding=0.0,
                    translation=frame.point((0.0, cap * hh, 0.0)),
                    rotation=frame.rotation,
                )
            )
        m.detail.append(
            Torus(
                major_radius=radius,
                minor_radius=0.008,
                translation=frame.point((0, 0, 0)),
                rotation=frame.rotation,
                albedo=STEEL,
                roughness=0.3,
            )
        )


MECH_SEED = 2_000
MECH_RIVET_SPACING = 0.03


def _mech_edits() -> list[EditBase]:
    m = _MechParts(MECH_SEED)
    _mech_legs(m)
    _mech_torso(m)
    _mech_arms(m)
    _mech_guns(m)
    _mech_back(m)
    _mech_armour_plates(m)
    _mech_conduits(m)
    _mech_radiator_and_hands(m)
    _mech_greebles(m, MECH_RIVET_SPACING)
    return [*m.structure, *m.detail, *m.paint]


def mech_model(name: str = "mech_10k") -> Model:
    """The mech (~10,000 edits, resolution 512)."""
    return _model(name, _mech_edits(), resolution=512)


# ----------------------------------------------------------------------------------------------------------------
# Props: pedestal, rock, ground slab
# ----------------------------------------------------------------------------------------------------------------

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
    return _model(name, edits, resolution=128)


PEDESTAL_TOP = 0.80


def rock_model(name: str = "rock") -> Model:
    """A boulder: a squashed markoid with blended lumps, chipped facets (subtracted cuboids) and moss paint."""
    rng = np.random.default_rng(3_000)
    stone = dict(albedo=(0.32, 0.30, 0.28), roughness=0.9)
    edits: list[EditBase] = [
        Markoid(radii=(0.40, 0.26, 0.32), powers=(3.0, 2.5, 3.0), translation=(0, 0.22, 0), **stone)
    ]
    for _ in range(6):
        d = _unit(rng.normal(size=3) * (1, 0.5, 1) + (0, 0.3, 0))
        edits.append(
            Ellipsoid(
                radii=_tuple(0.12 + 0.08 * rng.random(3)),
                translation=_tuple((0, 0.2, 0) + 0.3 * d),
                blend=0.08,
                **stone,
            )
        )
    for _ in range(5):
        d = _unit(rng.normal(size=3) + (0, 0.6, 0))
        q = _quat_y_to(d)
        edits.append(
            Cuboid(
                op="subtract",
                half_extents=(0.3, 0.1, 0.3),
                translation=_tuple((0, 0.2, 0) + 0.42 * d),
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
    return _model(name, edits, resolution=96)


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
    return _model(name, edits, resolution=256)


# ----------------------------------------------------------------------------------------------------------------
# Scenes
# ----------------------------------------------------------------------------------------------------------------


def _tiny_scene() -> Scene:
    return _single_model_scene(critter_model())


def _head_1k_scene() -> Scene:
    return _single_model_scene(lion_model("head_1k", 1_000, False, 384), yaw=25.0, pitch=8.0, box=LION_BOX)


def _head_50k_scene() -> Scene:
    return _single_model_scene(lion_model("head_50k", 50_000, True, 512), yaw=25.0, pitch=8.0, box=LION_BOX)


def _mech_scene() -> Scene:
    return _single_model_scene(mech_model(), yaw=35.0, pitch=10.0)


def _instances_scene() -> Scene:
    """Five critters (three moving), three rocks (one tumbling) on a ground slab."""
    critter, rock, ground = critter_model("critter"), rock_model(), ground_model()
    spin = _quat_axis_angle((0, 1, 0), 1.0)

    def yaw(deg):
        return _quat_axis_angle((0, 1, 0), deg)

    instances = [
        Instance(model="ground"),
        Instance(model="critter", translation=(0.0, 0.0, 0.0), rotation=yaw(15.0), scale=1.0),
        Instance(
            model="critter",
            translation=(0.7, 0.0, 0.4),
            rotation=yaw(-40.0),
            scale=0.8,
            motion=Motion(linear=(0.3, 0.0, 0.1)),
        ),
        Instance(
            model="critter",
            translation=(-0.8, 0.0, 0.3),
            rotation=yaw(60.0),
            scale=1.3,
            motion=Motion(angular=(0.0, 1.5, 0.0)),
        ),
        Instance(model="critter", translation=(0.4, 0.0, -0.8), rotation=yaw(180.0), scale=0.6),
        Instance(
            model="critter",
            translation=(-0.3, 0.45, -0.5),
            rotation=_quat_mul(yaw(90.0), spin),
            scale=0.9,
            motion=Motion(linear=(0.0, 0.5, 0.0), angular=(0.5, 0.0, 0.8)),
        ),
        Instance(model="rock", translation=(-0.5, 0.0, -0.6), rotation=yaw(30.0), scale=1.0),
        Instance(model="rock", translation=(1.2, 0.0, -0.3), rotation=yaw(-70.0), scale=0.6),
        Instance(
            model="rock",
            translation=(-1.3, 0.0, 0.9),
            rotation=yaw(120.0),
            scale=0.45,
            motion=Motion(angular=(0.0, 0.0, 2.0)),
        ),
    ]
    return Scene(
        models=(critter, rock, ground),
        instances=tuple(instances),
        camera=Camera(position=(0.0, 1.6, 3.4), target=(0.0, 0.25, -0.1), fov_y=40.0, resolution=(640, 360)),
        lights=_studio_lights(),
        environment=GradientSky(),
    )


def _default_scene() -> Scene:
    """The lion bust on a pedestal on the ground slab; a sun, a warm spot, a gradient sky and light fog."""
    head, pedestal, ground = lion_model("head_1k", 1_000, False, 384), pedestal_model(), ground_model()
    head_y = PEDESTAL_TOP - LION_NECK_BOTTOM - 0.03  # the neck sits in the pedestal's top; the mane drapes over it
    target = (0.0, 1.0, 0.0)
    return Scene(
        models=(head, pedestal, ground),
        instances=(
            Instance(model="ground"),
            Instance(model="pedestal"),
            Instance(model="head_1k", translation=(0.0, head_y, 0.0), rotation=_quat_axis_angle((0, 1, 0), 15.0)),
        ),
        camera=Camera(position=(1.5, 1.55, 3.8), target=target, fov_y=32.0, resolution=(640, 360)),
        lights=(
            Sun(direction=(-0.4, -0.8, -0.45), irradiance=2.5, colour=(1.0, 0.93, 0.82)),
            Spot(
                position=(-1.5, 2.6, 1.6),
                direction=_tuple(np.subtract(target, (-1.5, 2.6, 1.6))),
                intensity=25.0,
                colour=(1.0, 0.8, 0.55),
                inner_angle=12.0,
                outer_angle=22.0,
            ),
        ),
        environment=GradientSky(zenith=(0.2, 0.35, 0.75), horizon=(0.75, 0.78, 0.82), ground=(0.2, 0.18, 0.16)),
        fog=Fog(sigma_s=0.03, sigma_a=0.005, g=0.3, bounds=FogBox(min=(-5.0, -0.2, -5.0), max=(5.0, 3.5, 5.0))),
    )


# ----------------------------------------------------------------------------------------------------------------
# Registry
# ----------------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Builtin:
    """A named built-in scene: ``build()`` constructs it (deterministically) from scratch."""

    name: str
    description: str
    build: Callable[[], Scene]


BUILTINS: dict[str, Builtin] = {
    b.name: b
    for b in (
        Builtin(
            "tiny", "a 12-edit critter (ellipsoids, a stroke tail, a carved mouth, painted belly and eyes)", _tiny_scene
        ),
        Builtin(
            "head_1k",
            "a lion head of 1,000 edits: blended skull, carved eyes/nose/mouth, fangs, stroke mane",
            _head_1k_scene,
        ),
        Builtin(
            "mech_10k",
            "a hard-surface bipedal mech of ~10,000 edits: armour panels, grooves, vents, rivets, "
            "cannons, missile pods, painted panels",
            _mech_scene,
        ),
        Builtin(
            "head_50k",
            "the lion head refined to 50,000 edits: fine mane strands, fur tufts, paint dabs",
            _head_50k_scene,
        ),
        Builtin(
            "instances",
            "5 critters (3 moving) and 3 rocks (1 tumbling) on a ground slab, as instances",
            _instances_scene,
        ),
        Builtin(
            "default",
            "the demo: the lion head on a stone pedestal; sun, spot, gradient sky and light fog",
            _default_scene,
        ),
    )
}


def names() -> list[str]:
    """The built-in scene names, in registry order."""
    return list(BUILTINS)


@functools.cache
def get(name: str) -> Scene:
    """The built-in scene ``name`` (built once per process); KeyError listing the names when unknown."""
    try:
        builtin = BUILTINS[name]
    except KeyError:
        raise KeyError(f"unknown built-in scene {name!r}; built-ins are: {', '.join(names())}") from None
    return builtin.build()

"""``mech_10k``: a hard-surface bipedal mech of armour panels, grooves, vents, rivets, weapons and paint."""

from __future__ import annotations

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
    Markoid,
    Pyramid,
    Stroke,
    Torus,
    TriangularPrism,
)
from ..scene import (
    Model,
)
from .mech_panels import (
    ACCENT,
    ARMOUR,
    ARMOUR_DARK,
    FEATURE_CDF,
    GLASS,
    JOINT,
    PANEL_FEATURES,
    STEEL,
    Face,
    Frame,
    accent,
    face_grooves,
    face_rivets,
    hazard,
)
from .shapes import (
    IDENTITY,
    Y_TO_X,
    Y_TO_Z,
    Vec,
    as_tuple,
    make_model,
    quat_axis_angle,
    quat_y_to,
    quats_y_to,
    unit_vectors,
)


@dataclass(frozen=True)
class _Panel:
    """A cuboid armour part kept for greebling: its frame, half extents, rounding and which faces show."""

    frame: Frame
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
        self.joints: list[tuple[Frame, float, float]] = []  # cylinders (frame, radius, half_height) for bolts

    def box(self, origin, half, rounding=0.02, rotation=IDENTITY, albedo=ARMOUR, faces="", roughness=0.45):
        frame = Frame(tuple(origin), rotation)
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
        frame = Frame(tuple(origin), rotation)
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
        wedge = quat_axis_angle((0, 1, 0), 90.0)  # the triangle stands in the yz plane: a toe ridge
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
                rotation=quat_axis_angle((1, 0, 0), -120.0),
                albedo=STEEL,
                roughness=0.3,
            )
        )
        m.cylinder((x, 0.18, 0.0), 0.075, 0.10, rotation=Y_TO_X)
        lean = quat_axis_angle((1, 0, 0), -8.0)
        m.box((x, 0.46, -0.02), (0.09, 0.26, 0.11), rotation=lean, faces="+x-x+z-z")
        m.cylinder((x, 0.44, -0.16), 0.03, 0.2, rotation=lean, albedo=STEEL, bolts=False)  # piston
        m.cylinder((x, 0.74, 0.02), 0.10, 0.11, rotation=Y_TO_X)
        m.structure.append(
            Pyramid(
                half_base=0.07, height=0.09, translation=(x, 0.74, 0.08), rotation=Y_TO_Z, albedo=ARMOUR, roughness=0.45
            )
        )
        m.box((x, 0.98, -0.03), (0.10, 0.22, 0.12), rotation=quat_axis_angle((1, 0, 0), 10.0), faces="+x-x+z")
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
                rotation=quat_axis_angle((0, 0, 1), -15.0 * s),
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


def _mech_armour_plates(m: _MechParts) -> None:
    """Add-on armour: hip skirt plates, shin guards, thigh and torso side plates, back fuel tanks, a searchlight
    and two hoses from the backpack to the arms."""

    def tilt(axis, deg):
        return quat_axis_angle(axis, deg)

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
    return pos, unit_vectors(tan)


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
            for q, c in zip(quats_y_to(tan).tolist(), pos.tolist(), strict=True):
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
        side = unit_vectors(np.cross(tan, np.array([0.0, 1.0, 0.0])) + 1e-9)
        for q, c in zip(quats_y_to(side).tolist(), pos.tolist(), strict=True):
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
                    translation=as_tuple(tip),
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
    return tuple(as_tuple(p) for p in ctrl)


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
        wrist = Frame((0.56 * s, 1.08, 0.26))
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
                        rotation=wrist.turn(quat_y_to(d)),
                        albedo=ARMOUR,
                        roughness=0.45,
                    )
                )
                base = base + 0.042 * d


def _greeble_face(m: _MechParts, panel: _Panel, axis: int, sign: float, spacing: float) -> None:
    """Detail one face of a cuboid part: panel grooves, rivet rows, and one or two features per panel."""
    rng = m.rng
    u, v = [a for a in range(3) if a != axis]
    face = Face(panel.frame, axis, sign, u, v, sign * panel.half[axis])
    inset = panel.rounding + 0.012
    hu, hv = panel.half[u] - inset, panel.half[v] - inset
    if hu < 0.02 or hv < 0.02:
        return
    nu = max(1, round(2 * hu / (0.06 + 0.04 * rng.random())))
    nv = max(1, round(2 * hv / (0.06 + 0.04 * rng.random())))
    m.detail += face_grooves(face, hu, hv, nu, nv)
    m.detail += face_rivets(face, hu, hv, spacing)
    pu_half, pv_half = hu / nu, hv / nv
    for i in range(nu):
        for j in range(nv):
            cu, cv = -hu + (2 * i + 1) * pu_half, -hv + (2 * j + 1) * pv_half
            eu, ev = pu_half - 0.015, pv_half - 0.015
            if eu < 0.015 or ev < 0.015:
                continue
            for _ in range(int(rng.integers(1, 5))):
                feature = PANEL_FEATURES[int(np.searchsorted(FEATURE_CDF, rng.random()))]
                target = m.paint if feature in (accent, hazard) else m.detail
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
    return make_model(name, _mech_edits(), resolution=512)

"""The sequence scenes: small, cheap scenes over time for convergence, ghosting and flicker (rendered at ~160×90 in
tests). Model resolutions stay at or below 96.

  seq_static        the critter on a stage; nothing moves (convergence to the bias floor).
  seq_orbit         the camera orbits the critter and a rock, 180° in 2 s on a 9-key path.
  seq_disocclusion  a rock slides away in front of the critter, which walks the other way: uncovered within 1 s.
  seq_lion_mouth    the lion head opens its mouth over 1 s: its lower jaw's edits turn about a hinge.
  seq_loose         seq_static with the critter loose: dabs along its surface over a warmer inner layer.
"""

from __future__ import annotations

import math

import numpy as np

from ..lights import GradientSky
from ..primitives import Biscuit, EditBase, Stroke, rotation_matrix
from ..scene import Camera, Instance, Model, Motion, Scene
from ..splat_style import LooseStyle, SplatLayer
from ..timeline import CameraKey, CameraPath, EditKey, EditTrack
from .lion import CHIN_CENTRE, LION_BOX, LOWER_JAW_CENTRE, MOUTH_CENTRE, lion_model
from .props import critter_model, rock_model
from .shapes import as_tuple, make_model, quat_axis_angle, quat_mul, single_model_scene, studio_lights

SEQUENCE_RESOLUTION = (640, 360)


def stage_model(name: str = "stage") -> Model:
    """A small round stage (biscuit, 2.4 m across, top at y = 0) at resolution 96: 2.5 cm voxels, 4 through it."""
    slab = Biscuit(
        radius=1.2, half_thickness=0.05, translation=(0.0, -0.05, 0.0), albedo=(0.4, 0.38, 0.35), roughness=0.9
    )
    return make_model(name, [slab], resolution=96)


def _scene(models, instances, camera: Camera) -> Scene:
    return Scene(
        models=tuple(models),
        instances=tuple(instances),
        camera=camera,
        lights=studio_lights(),
        environment=GradientSky(),
    )


def _static_scene() -> Scene:
    """The critter on the stage, seen from the front and a little above."""
    camera = Camera(position=(0.45, 0.55, 1.3), target=(0.0, 0.18, 0.0), fov_y=35.0, resolution=SEQUENCE_RESOLUTION)
    instances = (Instance(model="stage"), Instance(model="critter", rotation=quat_axis_angle((0, 1, 0), 20.0)))
    return _scene((critter_model("critter"), stage_model()), instances, camera)


# Dabs two voxels apart, each seven voxels across, over a warmer layer a voxel and a half inside: the talk's look.
LOOSE_CRITTER = LooseStyle(
    spacing=2.0, size=0.035, brush="dab", size_jitter=0.3, tint_jitter=0.15,
    layers=(SplatLayer(inset=1.5, tint=(1.0, 0.6, 0.45), size=1.25),),
)  # fmt: skip


def _loose_scene() -> Scene:
    """:func:`_static_scene` with the critter loose (:data:`LOOSE_CRITTER`)."""
    static = _static_scene()
    models = tuple(m.model_copy(update={"style": LOOSE_CRITTER}) if m.name == "critter" else m for m in static.models)
    return static.model_copy(update={"models": models})


ORBIT_KEYS = 9
ORBIT_SECONDS = 2.0


def orbit_path(centre, radius: float, height: float, degrees: float, seconds: float, keys: int) -> CameraPath:
    """``keys`` keys evenly spaced over ``seconds`` on a circle of ``radius`` about the vertical through ``centre``,
    at ``height`` above it, sweeping ``degrees`` of azimuth from -degrees/2 (0°: on +z), looking at ``centre``."""
    centre = np.asarray(centre, dtype=np.float64)
    out = []
    for k in range(keys):
        azimuth = math.radians(degrees * (k / (keys - 1) - 0.5))
        offset = (radius * math.sin(azimuth), height, radius * math.cos(azimuth))
        out.append(
            CameraKey(time=seconds * k / (keys - 1), position=as_tuple(centre + offset), target=as_tuple(centre))
        )
    return CameraPath(keys=tuple(out))


def _orbit_scene() -> Scene:
    """The critter and a rock behind it on the stage; the camera orbits them, 180° in 2 s."""
    centre = (0.0, 0.18, 0.0)
    path = orbit_path(centre, 1.4, 0.45, 180.0, ORBIT_SECONDS, ORBIT_KEYS)
    start = path.keys[0]
    camera = Camera(position=start.position, target=start.target, fov_y=35.0, resolution=SEQUENCE_RESOLUTION, path=path)
    instances = (
        Instance(model="stage"),
        Instance(model="critter"),
        Instance(model="rock", translation=(-0.35, 0.0, -0.45), rotation=quat_axis_angle((0, 1, 0), 30.0), scale=0.6),
    )
    return _scene((critter_model("critter"), rock_model(), stage_model()), instances, camera)


def _disocclusion_scene() -> Scene:
    """A rock 0.6 m in front of the critter hides it from the camera at t = 0 and slides right at 0.5 m/s while the
    critter walks left at 0.1 m/s: the critter is in full view by t ≈ 0.9 s (frame 27 at 30 fps)."""
    camera = Camera(position=(0.0, 0.25, 2.2), target=(0.0, 0.2, 0.0), fov_y=35.0, resolution=SEQUENCE_RESOLUTION)
    instances = (
        Instance(model="stage"),
        Instance(model="critter", motion=Motion(linear=(-0.1, 0.0, 0.0))),
        Instance(
            model="rock",
            translation=(0.0, 0.0, 0.6),
            rotation=quat_axis_angle((0, 1, 0), 10.0),
            scale=0.8,
            motion=Motion(linear=(0.5, 0.0, 0.0)),
        ),
    )
    return _scene((critter_model("critter"), rock_model(), stage_model()), instances, camera)


JAW_HINGE = np.array([0.0, -0.07, -0.01])  # the lower jaw turns about the x axis through here
JAW_OPEN = 22.0  # degrees at t = 1 s
MOUTH_KEYS = 5
MOUTH_SCALE = 1.7  # the mouth's carved cavity grows to this scale as the jaw opens


def _anchor(edit: EditBase) -> np.ndarray:
    """Where an edit sits: its translation, or a stroke's first control point in the world."""
    if not isinstance(edit, Stroke):
        return np.asarray(edit.translation)
    return np.asarray(edit.translation) + edit.scale * rotation_matrix(edit.rotation) @ np.asarray(edit.points[0])


def _on_the_jaw(model: Model) -> list[int]:
    """The edits that move with the lower jaw: the lower fangs (the cones pointing up), the jaw and chin masses and
    everything anchored below the mouth within normalised radius 1.05 of either (tongue, fur tufts, paint); the
    mane's roots lie beyond 1.08 of every face mass."""
    masses = [e for e in model.edits if e.op == "add" and e.translation in (LOWER_JAW_CENTRE, CHIN_CENTRE)]

    def near(p: np.ndarray, mass: EditBase) -> bool:
        local = rotation_matrix(mass.rotation).T @ (p - np.asarray(mass.translation)) / np.asarray(mass.radii)
        return bool(np.linalg.norm(local) <= 1.05)

    def moves(e: EditBase) -> bool:
        if e.type == "cone":
            return e.radius_top == 0
        p = _anchor(e)
        return p[1] < MOUTH_CENTRE[1] and any(near(p, mass) for mass in masses)

    return [i for i, e in enumerate(model.edits) if moves(e)]


def _hinge_track(index: int, edit: EditBase, degrees, times) -> EditTrack:
    """Keys turning ``edit`` rigidly about the jaw hinge by ``degrees[k]`` at ``times[k]``: ``T' = h + R (T - h)``,
    ``q' = q_R · q``."""
    keys = []
    for t, angle in zip(times, degrees, strict=True):
        turn = quat_axis_angle((1, 0, 0), angle)
        origin = np.asarray(edit.translation)
        moved = origin + (rotation_matrix(turn) - np.eye(3)) @ (origin - JAW_HINGE)  # exactly T at θ = 0
        keys.append(EditKey(time=t, translation=as_tuple(moved), rotation=quat_mul(turn, edit.rotation)))
    return EditTrack(edit=index, keys=tuple(keys))


def lion_mouth_animation(model: Model) -> tuple[EditTrack, ...]:
    """The lion's mouth opening over 1 s: the jaw's edits (:func:`_on_the_jaw`) turn down by JAW_OPEN degrees,
    eased (``θ = JAW_OPEN (3u² - 2u³)``, u = t / 1 s), and the carved mouth grows in place to MOUTH_SCALE as they
    do, baring the upper fangs."""
    u = np.linspace(0.0, 1.0, MOUTH_KEYS)
    ease = 3 * u**2 - 2 * u**3
    tracks = [_hinge_track(i, model.edits[i], (JAW_OPEN * ease).tolist(), u.tolist()) for i in _on_the_jaw(model)]
    mouth = next(
        i
        for i, e in enumerate(model.edits)
        if e.op == "subtract" and e.type == "ellipsoid" and np.allclose(e.translation, MOUTH_CENTRE)
    )
    scales = model.edits[mouth].scale * (1.0 + (MOUTH_SCALE - 1.0) * ease)
    grow = EditTrack(edit=mouth, keys=tuple(EditKey(time=t, scale=s) for t, s in zip(u, scales, strict=True)))
    return tuple(sorted([*tracks, grow], key=lambda track: track.edit))


def _lion_mouth_scene() -> Scene:
    """The 1,000-edit lion head at resolution 96, opening its mouth over 1 s, seen from the front, a little below."""
    head = lion_model("lion_mouth", 1_000, False, 96)
    head = Model(**{**dict(head), "animation": lion_mouth_animation(head)})
    return single_model_scene(head, yaw=20.0, pitch=-5.0, box=LION_BOX)

"""The built-in scenes and their registry (``names()``, ``get(name)``)."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..lights import GradientSky, Spot, Sun
from ..scene import Box as FogBox
from ..scene import Camera, Fog, Instance, Motion, Scene
from .lion import LION_BOX, LION_NECK_BOTTOM, lion_model
from .mech import mech_model
from .props import PEDESTAL_TOP, critter_model, ground_model, pedestal_model, rock_model
from .sequences import _disocclusion_scene, _lion_mouth_scene, _loose_scene, _orbit_scene, _static_scene
from .shapes import as_tuple, quat_axis_angle, quat_mul, single_model_scene, studio_lights


def _tiny_scene() -> Scene:
    return single_model_scene(critter_model())


def _head_1k_scene() -> Scene:
    return single_model_scene(lion_model("head_1k", 1_000, False, 384), yaw=25.0, pitch=8.0, box=LION_BOX)


def _head_50k_scene() -> Scene:
    return single_model_scene(lion_model("head_50k", 50_000, True, 512), yaw=25.0, pitch=8.0, box=LION_BOX)


def _mech_scene() -> Scene:
    return single_model_scene(mech_model(), yaw=35.0, pitch=10.0)


def _instances_scene() -> Scene:
    """Five critters (three moving), three rocks (one tumbling) on a ground slab."""
    critter, rock, ground = critter_model("critter"), rock_model(), ground_model()
    spin = quat_axis_angle((0, 1, 0), 1.0)

    def yaw(deg):
        return quat_axis_angle((0, 1, 0), deg)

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
            rotation=quat_mul(yaw(90.0), spin),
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
        lights=studio_lights(),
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
            Instance(model="head_1k", translation=(0.0, head_y, 0.0), rotation=quat_axis_angle((0, 1, 0), 15.0)),
        ),
        camera=Camera(position=(1.5, 1.55, 3.8), target=target, fov_y=32.0, resolution=(640, 360)),
        lights=(
            Sun(direction=(-0.4, -0.8, -0.45), irradiance=2.5, colour=(1.0, 0.93, 0.82)),
            Spot(
                position=(-1.5, 2.6, 1.6),
                direction=as_tuple(np.subtract(target, (-1.5, 2.6, 1.6))),
                intensity=25.0,
                colour=(1.0, 0.8, 0.55),
                inner_angle=12.0,
                outer_angle=22.0,
            ),
        ),
        environment=GradientSky(zenith=(0.2, 0.35, 0.75), horizon=(0.75, 0.78, 0.82), ground=(0.2, 0.18, 0.16)),
        fog=Fog(sigma_s=0.03, sigma_a=0.005, g=0.3, bounds=FogBox(min=(-5.0, -0.2, -5.0), max=(5.0, 3.5, 5.0))),
    )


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
        Builtin("seq_static", "a sequence: the critter on a stage, nothing moving (convergence)", _static_scene),
        Builtin(
            "seq_orbit",
            "a sequence: the camera orbits the critter and a rock, 180° in 2 s on a 9-key path",
            _orbit_scene,
        ),
        Builtin(
            "seq_disocclusion",
            "a sequence: a rock slides away from in front of the critter, uncovering it within 1 s",
            _disocclusion_scene,
        ),
        Builtin(
            "seq_lion_mouth",
            "a sequence: the 1,000-edit lion head (resolution 96) opens its mouth over 1 s, its jaw's edits keyframed",
            _lion_mouth_scene,
        ),
        Builtin(
            "seq_loose",
            "a sequence: seq_static with the critter loose, dabs along its surface over a warmer inner layer",
            _loose_scene,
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

"""What a rendering is of: the identity ``frame.json`` and ``reference.json`` record, so that a comparison refuses
to score two renderings of different things instead of reporting a plausible wrong number.

- ``scene``: SHA-256 of the scene document without its camera (every model and edit, instance, light, environment
  and fog), its first :data:`~shared_scene.cache.KEY_DIGITS` hex digits; an environment map is named by its path (the
  reference cache also hashes its bytes);
- ``camera``: the same of the camera record as rendered, after any scaling (its resolution is part of it);
- ``time``: the instant rendered, in seconds (realtime frame f is at ``f · frame_dt``; the ground truth at 0);
- ``moving``: whether anything moves (a camera path, an instance's motion, an animated edit: :attr:`Scene.animated`),
  the only case in which the instant changes what is seen.
"""

from __future__ import annotations

import hashlib

from .cache import KEY_DIGITS
from .scene import Scene


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:KEY_DIGITS]


def identity(scene: Scene, time: float) -> dict:
    """The identity of a rendering of ``scene`` at ``time`` (module docstring)."""
    return {
        "scene": _digest(scene.model_dump_json(exclude={"camera"})),
        "camera": _digest(scene.camera.model_dump_json()),
        "time": float(time),
        "moving": scene.animated,
    }


def identity_over_time(scene: Scene):
    """``identity(scene, t)`` as a function of t, the scene's and camera's hashes computed once (for the frames of
    a sequence: a large scene's document takes a noticeable time to hash)."""
    fixed = identity(scene, 0.0)
    return lambda time: {**fixed, "time": float(time)}


def differences(a: dict, b: dict) -> list[str]:
    """What differs between two identities, in words (empty when they render the same thing)."""
    out = []
    if a["scene"] != b["scene"]:
        out.append(f"different scenes (scene hash {a['scene']} against {b['scene']})")
    if a["camera"] != b["camera"]:
        out.append(f"different cameras (camera hash {a['camera']} against {b['camera']})")
    if (a["moving"] or b["moving"]) and a["time"] != b["time"]:
        out.append(f"different instants of a moving scene (t = {a['time']:g} s against {b['time']:g} s)")
    return out

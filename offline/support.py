"""What the ground truth cannot render faithfully, found before any meshing starts.

- The camera must not sit on a face of the fog box: the medium its rays start in would be ambiguous, and rays
  leaving the face would never cross it.
- An environment map must exist and be a readable EXR with R, G and B (:func:`shared_scene.io.environment_map_problem`,
  the test a scene file's loading makes).
- A loose model's texture must be a readable PNG in the scene's folder (:func:`shared_scene.splat_brush.texture_issues`,
  the same test).
- Fog everywhere (no bounds) may not meet an environment that emits and a light together: Mitsuba's ``volpath``
  then under-weights the environment's light by about the chance of picking it among the emitters (measured with
  a sun and a constant sky: the in-scattered light of both is 0.066 against 0.102 for the sum of each alone; with
  a box of fog, or one emitter, the light adds up).

Instances may cross the fog box freely: surfaces are opaque and carry no media, so volpath keeps the medium a ray
is in across them and only the box's faces change it (tested: a slab in a fog box against the closed form).
Moving instances are rendered at t = 0, the instant of the realtime frame 0; motion blur is not part of the
ground truth.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from shared_scene.errors import Issue, SceneError
from shared_scene.io import environment_map_problem
from shared_scene.scene import Box, Scene
from shared_scene.splat_brush import texture_issues

INSIDE, OUTSIDE, ON_FACE = "inside", "outside", "on a face"


def box_side(box: Box, p) -> str:
    """INSIDE when ``p`` is strictly inside the box, OUTSIDE when strictly outside, else ON_FACE."""
    lo, hi, p = np.asarray(box.min), np.asarray(box.max), np.asarray(p)
    if np.all((p > lo) & (p < hi)):
        return INSIDE
    if np.any((p < lo) | (p > hi)):
        return OUTSIDE
    return ON_FACE


def camera_fog_side(scene: Scene) -> str:
    """Where the camera lies against the fog: INSIDE for fog everywhere, OUTSIDE without fog."""
    if scene.fog is None:
        return OUTSIDE
    if scene.fog.bounds is None:
        return INSIDE
    return box_side(scene.fog.bounds, scene.camera.position)


def unsupported(scene: Scene, folder: Path) -> list[Issue]:
    """Every combination of ``scene`` the ground truth would render wrongly (module docstring), as field issues."""
    issues = []
    if camera_fog_side(scene) == ON_FACE:
        issues.append(Issue("camera.position", "lies on a face of the fog box; move it inside or outside"))
    env = scene.environment
    if env.sidecar is not None:
        path = folder / getattr(env, env.sidecar)
        if not path.is_file():
            issues.append(Issue("environment.path", f"no such file: {path}"))
        elif (problem := environment_map_problem(path)) is not None:
            issues.append(Issue("environment.path", f"{path}: {problem}"))
    issues += texture_issues(scene, folder)
    if scene.fog is not None and scene.fog.bounds is None and scene.lights and env.emits:
        issues.append(
            Issue(
                "fog.bounds", "fog everywhere with the environment and a light: give the fog a box (module docstring)"
            )
        )
    return issues


def require_supported(scene: Scene, folder: Path, source: str) -> None:
    """Raise a :class:`SceneError` naming ``source`` when :func:`unsupported` finds anything."""
    issues = unsupported(scene, folder)
    if issues:
        raise SceneError(source, issues)

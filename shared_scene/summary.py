"""Plain-data summaries of scenes and models, for ``claybench info`` / ``scenes`` (tables and ``--json``)."""

from __future__ import annotations

from collections import Counter

from .scene import Model, Scene


def model_summary(model: Model) -> dict:
    lo, hi = model.bounds()
    dims = model.grid_dims()
    return {
        "name": model.name,
        "edit_count": len(model.edits),
        "operations": dict(Counter(e.op for e in model.edits)),
        "primitives": dict(Counter(e.type for e in model.edits)),
        "bounds_min": [float(x) for x in lo],
        "bounds_max": [float(x) for x in hi],
        "voxel_size": model.voxel_pitch(),
        "grid": list(dims),
        "voxel_count": int(dims[0]) * int(dims[1]) * int(dims[2]),
        "edits_file": model.edits_file,
    }


def scene_summary(scene: Scene) -> dict:
    cam = scene.camera
    return {
        "edit_count": scene.edit_count(),
        "models": [model_summary(m) for m in scene.models],
        "instances": [
            {"model": i.model, "translation": list(i.translation), "scale": i.scale, "moving": i.motion is not None}
            for i in scene.instances
        ],
        "camera": {"type": cam.type, "fov_y": cam.fov_y, "resolution": list(cam.resolution)},
        "lights": [light.type for light in scene.lights],
        "environment": scene.environment.type,
        "fog": None if scene.fog is None else {"sigma_s": scene.fog.sigma_s, "sigma_a": scene.fog.sigma_a},
    }


def builtin_summary(name: str) -> dict:
    """A built-in scene's name, description, edit count, models (name, edit count) and instance count."""
    from . import builtin

    scene = builtin.get(name)
    return {
        "name": name,
        "description": builtin.BUILTINS[name].description,
        "edit_count": scene.edit_count(),
        "models": [{"name": m.name, "edit_count": len(m.edits)} for m in scene.models],
        "instances": len(scene.instances),
    }

"""The ground-truth reference set of a scene, each noisy reference with the variance of its mean over K independent
seeds (see :mod:`offline.render`), written as one EXR plus PNG previews.

Stages: ``radiance`` (full path tracing); ``direct.<light>`` for each light and the environment (that emitter
alone, one bounce, fog attenuating but not scattering); ``fog`` (single scattering in the fog from every emitter,
surfaces black and the environment hidden from camera rays); ``AO``; and the AOVs.
EXR channels: ``R G B`` and ``var.R var.G var.B`` (radiance); ``<stage>.R …`` and ``<stage>.var.R …`` for the
other stages; ``AO``, ``var.AO``, ``Z`` (view depth), ``N.X N.Y N.Z`` (shading normal), ``albedo.R albedo.G
albedo.B``, ``roughness``, ``coverage``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from shared_scene.files import refuse_existing
from shared_scene.imageio import linear_to_srgb, write_exr, write_png
from shared_scene.scene import Scene

from .aov import AOVs, render_ao, render_aovs
from .render import Reference, mean_and_variance, model_mesh, render_seed
from .translate import Isolate, ModelMesh, emitters, mitsuba_scene

OUTPUTS = ("reference.exr", "radiance.png", "ao.png", "normal.png", "albedo.png")


BLACK = {"type": "diffuse", "reflectance": 0.0}


@dataclass(frozen=True)
class ReferenceSet:
    stages: dict[str, Reference]  # "radiance", "direct.<light>", "fog"
    ao: Reference
    aovs: AOVs
    ao_distance: float

    @property
    def radiance(self) -> Reference:
        return self.stages["radiance"]


def stages(scene: Scene, folder: Path, max_depth: int) -> dict[str, tuple[Isolate, int]]:
    """Each reference stage's isolation and path depth (module docstring)."""
    fog = scene.fog is not None
    out = {"radiance": (Isolate(), max_depth)}
    for key in emitters(scene, folder):
        out[f"direct.{key}"] = (Isolate(lights=(key,), fog_albedo=0.0 if fog else None), 2)
    if fog:
        out["fog"] = (Isolate(bsdf=BLACK, hide_emitters=True), 2)
    return out


def render_reference(
    scene: Scene,
    folder: Path,
    spp: int,
    seeds: int,
    ao_distance: float = 0.5,
    max_depth: int = 8,
    meshes: dict[str, ModelMesh] | None = None,
    on_stage: Callable[[str], None] | None = None,
) -> ReferenceSet:
    """Every stage over ``seeds`` seeds of ``spp`` samples, AO and the AOVs; ``on_stage(name)`` after each stage."""
    if seeds < 2:
        raise ValueError("seeds: at least 2 are needed to estimate the reference's own variance")
    meshes = meshes or {m.name: model_mesh(m) for m in scene.models}
    plan = stages(scene, folder, max_depth)
    # One Mitsuba scene (one BVH build) per stage; the seeds only reseed its sampler.
    images: dict[str, list[np.ndarray]] = {}
    for name, (isolate, depth) in plan.items():
        mi_scene = mitsuba_scene(scene, folder, meshes, spp, max_depth=depth, isolate=isolate)
        images[name] = [render_seed(mi_scene, spp, k) for k in range(seeds)]
        if name == "radiance":
            full = mi_scene
        if on_stage is not None:
            on_stage(name)
    ao = [render_ao(full, scene.camera, spp, ao_distance, seed=2 * k + 1) for k in range(seeds)]
    aovs = render_aovs(full, scene.camera, spp, seed=0)
    refs = {name: mean_and_variance(imgs, spp) for name, imgs in images.items()}
    return ReferenceSet(refs, mean_and_variance(ao, spp), aovs, ao_distance)


def write_reference(ref: ReferenceSet, out_dir: Path, overwrite: bool = False) -> list[Path]:
    """The EXR (channels in the module docstring) and sRGB previews; refuses to replace files unless asked."""
    targets = [out_dir / name for name in OUTPUTS]
    refuse_existing(targets, overwrite)
    rad, ao, aov = ref.radiance, ref.ao, ref.aovs
    channels = {c: rad.mean[..., i] for i, c in enumerate("RGB")}
    channels.update({f"var.{c}": rad.variance[..., i] for i, c in enumerate("RGB")})
    for name, stage in ref.stages.items():
        if name != "radiance":
            channels.update({f"{name}.{c}": stage.mean[..., i] for i, c in enumerate("RGB")})
            channels.update({f"{name}.var.{c}": stage.variance[..., i] for i, c in enumerate("RGB")})
    channels.update(
        {"AO": ao.mean, "var.AO": ao.variance, "Z": aov.depth, "roughness": aov.roughness, "coverage": aov.coverage}
    )
    channels.update({f"N.{c}": aov.normal[..., i] for i, c in enumerate("XYZ")})
    channels.update({f"albedo.{c}": aov.albedo[..., i] for i, c in enumerate("RGB")})
    comment = f"claybench ground truth: {rad.seeds} seeds x {rad.spp} spp, AO distance {ref.ao_distance}"
    write_exr(targets[0], channels, comment)
    write_png(targets[1], linear_to_srgb(rad.mean))
    write_png(targets[2], linear_to_srgb(np.repeat(ao.mean[..., None], 3, -1)))
    write_png(targets[3], 0.5 + 0.5 * aov.normal)
    write_png(targets[4], linear_to_srgb(aov.albedo))
    return targets

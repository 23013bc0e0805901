"""The ground-truth reference set of a scene, each noisy reference with the variance of its mean over K independent
seeds (see :mod:`offline.render`), written as one EXR plus PNG previews.

Stages: ``radiance`` (full path tracing); ``direct.<light>`` for each light and the environment (that emitter
alone, one bounce, fog attenuating but not scattering); ``fog`` (single scattering in the fog from every emitter,
surfaces black and the environment hidden from camera rays); ``AO``; and the AOVs.
EXR channels: ``R G B`` and ``var.R var.G var.B`` (radiance); ``<stage>.R …`` and ``<stage>.var.R …`` for the
other stages; ``AO``, ``var.AO``, ``Z`` (view depth), ``N.X N.Y N.Z`` (shading normal), ``albedo.R albedo.G
albedo.B``, ``roughness``, ``coverage``, and each AOV's variance of the mean over the seeds as ``var.Z``, ``var.N.X``
… (the AOVs are averages of jittered rays per pixel, so they carry noise too).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from shared_scene.errors import ClaybenchError
from shared_scene.files import read_document, refuse_existing, write_document
from shared_scene.imageio import linear_to_srgb, read_exr, write_exr, write_png
from shared_scene.scene import Scene

from .aov import AOVs, aov_mean_and_variance, render_ao, render_aovs
from .render import Reference, mean_and_variance, model_mesh, render_seed
from .translate import Isolate, ModelMesh, emitters, mitsuba_scene

OUTPUTS = ("reference.exr", "radiance.png", "ao.png", "normal.png", "albedo.png", "reference.json")
FORMAT = "claybench-reference"


BLACK = {"type": "diffuse", "reflectance": 0.0}


@dataclass(frozen=True)
class ReferenceSet:
    stages: dict[str, Reference]  # "radiance", "direct.<light>", "fog"
    ao: Reference
    aovs: AOVs  # mean over the seeds
    aov_variance: AOVs  # variance of that mean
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
        if on_stage is not None:
            on_stage(name)
    # AO and the AOVs see surfaces only: without the fog, whose box would otherwise be hit as geometry.
    surfaces = mitsuba_scene(scene.model_copy(update={"fog": None}), folder, meshes, spp, max_depth=1)
    ao = [render_ao(surfaces, scene.camera, spp, ao_distance, seed=2 * k + 1) for k in range(seeds)]
    aovs, aov_variance = aov_mean_and_variance(
        [render_aovs(surfaces, scene.camera, spp, seed=2 * k) for k in range(seeds)], spp
    )
    refs = {name: mean_and_variance(imgs, spp) for name, imgs in images.items()}
    return ReferenceSet(refs, mean_and_variance(ao, spp), aovs, aov_variance, ao_distance)


def write_reference(ref: ReferenceSet, out_dir: Path, meta: dict, overwrite: bool = False) -> list[Path]:
    """The EXR (channels in the module docstring), sRGB previews and ``reference.json`` (``meta`` plus spp, seeds
    and AO distance); refuses to replace files unless asked."""
    targets = [out_dir / name for name in OUTPUTS]
    refuse_existing(targets, overwrite)
    rad, ao, aov = ref.radiance, ref.ao, ref.aovs
    channels = {c: rad.mean[..., i] for i, c in enumerate("RGB")}
    channels.update({f"var.{c}": rad.variance[..., i] for i, c in enumerate("RGB")})
    for name, stage in ref.stages.items():
        if name != "radiance":
            channels.update({f"{name}.{c}": stage.mean[..., i] for i, c in enumerate("RGB")})
            channels.update({f"{name}.var.{c}": stage.variance[..., i] for i, c in enumerate("RGB")})
    channels.update({"AO": ao.mean, "var.AO": ao.variance})
    for prefix, a in (("", aov), ("var.", ref.aov_variance)):
        channels.update({f"{prefix}Z": a.depth, f"{prefix}roughness": a.roughness, f"{prefix}coverage": a.coverage})
        channels.update({f"{prefix}N.{c}": a.normal[..., i] for i, c in enumerate("XYZ")})
        channels.update({f"{prefix}albedo.{c}": a.albedo[..., i] for i, c in enumerate("RGB")})
    comment = f"claybench ground truth: {rad.seeds} seeds x {rad.spp} spp, AO distance {ref.ao_distance}"
    write_exr(targets[0], channels, comment)
    write_png(targets[1], linear_to_srgb(rad.mean))
    write_png(targets[2], linear_to_srgb(np.repeat(ao.mean[..., None], 3, -1)))
    write_png(targets[3], 0.5 + 0.5 * aov.normal)
    write_png(targets[4], linear_to_srgb(aov.albedo))
    fields = {"spp": rad.spp, "seeds": rad.seeds, "ao_distance": ref.ao_distance, **meta}
    write_document(targets[5], FORMAT, fields)
    return targets


def read_reference(folder: Path) -> tuple[dict[str, np.ndarray], dict]:
    """(the EXR planes, the reference.json document) of a folder :func:`write_reference` wrote."""
    folder = Path(folder)
    meta = read_document(folder / OUTPUTS[5], FORMAT, "claybench gt")
    exr = folder / OUTPUTS[0]
    if not exr.is_file():
        raise ClaybenchError(f"{exr}: no such file; is {folder} the output of `claybench gt`?")
    return read_exr(exr), meta

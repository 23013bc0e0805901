"""The ground-truth reference set of a scene, each noisy reference with the variance of its mean over K independent
seeds (see :mod:`offline.render`), written by :mod:`offline.io` as one EXR plus PNG previews.

Stages: ``radiance`` (full path tracing); ``direct.<light>`` for each light and the environment (that emitter
alone, one bounce, fog attenuating but not scattering); ``fog`` (single scattering in the fog from every emitter,
surfaces black and the environment hidden from camera rays); ``indirect`` (paths with exactly one interreflection,
every emitter, fog attenuating but not scattering); ``AO``; and the AOVs. Mitsuba path traces the radiance; the
other stages come from one pass of :mod:`offline.one_bounce` over the same meshes. Not a stage: the ``residual``
(:meth:`ReferenceSet.residual`), the radiance less the sum of the stages, reported and never matched.
EXR channels: ``R G B`` and ``var.R var.G var.B`` (radiance); ``<stage>.R …`` and ``<stage>.var.R …`` for the
other stages; ``residual.var.R …`` (the residual's variance; its mean follows from the stages); ``AO``, ``var.AO``,
``Z`` (view depth), ``N.X N.Y N.Z`` (shading normal), ``albedo.R albedo.G albedo.B``, ``roughness``, ``coverage``,
and each AOV's variance of the mean over the seeds as ``var.Z``, ``var.N.X`` … (the AOVs are averages of jittered
rays per pixel, so they carry noise too). A set written before ``indirect`` existed reads back without it and
without a residual (:mod:`offline.reference_cache` does not serve it for a new one).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from shared_scene.executors import Executor
from shared_scene.identity import identity
from shared_scene.imageio import exr_plane, stage_image, stage_names, stage_prefix
from shared_scene.layers import AO, FOG, INDIRECT, RADIANCE, RESIDUAL, direct
from shared_scene.progress import Progress, silent
from shared_scene.scene import Scene
from shared_scene.splat_brush import brush_of

from . import pilot
from .aov import AOVs, aov_mean_and_variance
from .one_bounce import OneBounce, render_one_bounce
from .render import Reference, mean_and_variance, model_mesh, render_seed
from .render import render as path_trace
from .settings import ReferenceSettings
from .splats import splat_mesh
from .support import require_supported
from .translate import Isolate, ModelMesh, emitters, instance_shapes, mitsuba_scene, splat_brushes

BLACK = {"type": "diffuse", "reflectance": 0.0}


@dataclass(frozen=True)
class ReferenceSet:
    """A scene's reference set (module docstring), rendered with ``settings``; ``meshes`` and ``timing`` are empty for
    a set read back from a folder (:mod:`offline.io`). ``timing`` (seconds): ``meshes_s``; ``render_s``, everything
    after meshing, and its parts ``scenes_s`` (Mitsuba scene and BVH builds), ``pilot_s``, ``radiance_s`` and
    ``one_bounce_s`` (every other stage, AO and the AOVs), or ``workers_s`` where an executor rendered the seeds.
    ``residual_variance``: the variance of :meth:`residual`'s mean, None in a set from before it."""

    stages: dict[str, Reference]  # "radiance", "direct.<light>", "fog", "indirect"
    ao: Reference
    aovs: AOVs  # mean over the seeds
    aov_variance: AOVs  # variance of that mean
    settings: ReferenceSettings
    scene: str  # the name of the scene it renders (a file or a built-in)
    resolution: tuple[int, int]  # (width, height) after settings.scale
    identity: dict | None  # what it renders (shared_scene.identity); None in a folder from before it was recorded
    meshes: dict[str, ModelMesh] = field(default_factory=dict)
    timing: dict[str, float] = field(default_factory=dict)
    source: str = "the reference"  # where it is from, for messages (a folder once read back)
    residual_variance: np.ndarray | None = None  # (H, W, 3)

    @property
    def radiance(self) -> Reference:
        return self.stages[RADIANCE]

    def residual(self) -> Reference | None:
        """The radiance less the sum of every other stage (each ``direct.<e>``, ``fog``, ``indirect``): the light
        the stages leave out (more than one interreflection, the fog's light beyond single scattering), with the
        variance of that mean over the seeds. None for a set from before the ``indirect`` stage, whose residual
        would hold that light too. Reported, never matched: it is not one of :attr:`stages`."""
        if self.residual_variance is None:
            return None
        staged = sum(stage.mean for name, stage in self.stages.items() if name != RADIANCE)
        rad = self.radiance
        return Reference(rad.mean - staged, self.residual_variance, rad.spp, rad.seeds)

    def noise_floors(self) -> dict[str, dict[str, float]]:
        """Each stage's noise floor, and AO's, beside the radiance's over the same pixels (``floor``, ``radiance``):
        the rms standard error of the mean over the pixels the stage covers (a non-zero mean or variance; AO: the
        pixels a camera ray hits), ``sqrt(mean σ²)`` of the variance of the mean over them and the three channels;
        of the values as the EXR stores them (float32), so a set read back gives the same."""
        hit = exr_plane(self.aovs.coverage) > 0
        radiance = exr_plane(self.radiance.variance).astype(np.float64).mean(-1)
        out = {}
        for name, ref in (*self.stages.items(), (AO, self.ao)):
            var, mean = (exr_plane(a).reshape(*a.shape[:2], -1) for a in (ref.variance, ref.mean))
            covered = hit if name == AO else np.any((mean != 0) | (var > 0), axis=-1)
            floors = (var[covered].astype(np.float64), radiance[covered]) if covered.any() else (np.zeros(1),) * 2
            out[name] = {"floor": float(np.sqrt(floors[0].mean())), "radiance": float(np.sqrt(floors[1].mean()))}
        return out

    def meta(self) -> dict:
        """The fields of ``reference.json``: the settings (``spp`` the radiance's, ``one_bounce_spp`` the other
        stages', AO's and the AOVs'), what it renders, and each stage's measured noise floor beside the radiance's on
        its pixels (:meth:`noise_floors`)."""
        s = self.settings
        return {
            "spp": s.spp, "one_bounce_spp": s.one_bounce_spp, "seeds": s.seeds, "ao_distance": s.ao_distance,
            "scene": self.scene, "resolution": list(self.resolution), "max_depth": s.max_depth,
            "mesh_factor": s.mesh_factor, "scale": s.scale, "time": s.time, "identity": self.identity,
            "noise_floor": self.noise_floors(),
        }  # fmt: skip

    def channels(self) -> dict[str, np.ndarray]:
        """The EXR planes (module docstring), as the file stores them (float32)."""
        ao, out = self.ao, {}
        for name, stage in self.stages.items():
            prefix = stage_prefix(name)
            out.update({f"{prefix}{c}": stage.mean[..., i] for i, c in enumerate("RGB")})
            out.update({f"{prefix}var.{c}": stage.variance[..., i] for i, c in enumerate("RGB")})
        if self.residual_variance is not None:
            out.update({f"{RESIDUAL}.var.{c}": self.residual_variance[..., i] for i, c in enumerate("RGB")})
        out.update({AO: ao.mean, f"var.{AO}": ao.variance})
        for prefix, a in (("", self.aovs), ("var.", self.aov_variance)):
            out.update({f"{prefix}Z": a.depth, f"{prefix}roughness": a.roughness, f"{prefix}coverage": a.coverage})
            out.update({f"{prefix}N.{c}": a.normal[..., i] for i, c in enumerate("XYZ")})
            out.update({f"{prefix}albedo.{c}": a.albedo[..., i] for i, c in enumerate("RGB")})
        return {k: exr_plane(v) for k, v in out.items()}

    @classmethod
    def from_channels(cls, planes: dict[str, np.ndarray], meta: dict, source: str) -> ReferenceSet:
        """The inverse of :meth:`channels` and :meth:`meta`."""
        fields = [k for k in ReferenceSettings.__dataclass_fields__ if k not in ("time", "one_bounce_spp")]
        settings = ReferenceSettings(
            **{k: meta[k] for k in fields},
            time=meta.get("time", 0.0),  # 0: a set from before time
            one_bounce_spp=meta.get("one_bounce_spp", meta["spp"]),  # equal to the radiance's before it
        )

        def rgb(prefix: str) -> np.ndarray:
            return np.stack([planes[f"{prefix}{c}"] for c in "RGB"], -1)

        def reference(stage: str) -> Reference:
            mean, variance = stage_image(planes, stage), stage_image(planes, stage, variance=True)
            if mean is None or variance is None:
                raise KeyError(f"{stage_prefix(stage)}R")
            return Reference(mean, variance, settings.stage_spp(stage), settings.seeds)

        others = [name for name in stage_names(planes) if name != RADIANCE]
        stages = {RADIANCE: reference(RADIANCE), **{name: reference(name) for name in others}}

        def aovs(prefix: str) -> AOVs:
            normal = np.stack([planes[f"{prefix}N.{c}"] for c in "XYZ"], -1)
            return AOVs(planes[f"{prefix}Z"], normal, rgb(f"{prefix}albedo."), planes[f"{prefix}roughness"],
                        planes[f"{prefix}coverage"])  # fmt: skip

        ao = Reference(planes[AO], planes[f"var.{AO}"], settings.one_bounce_spp, settings.seeds)
        resolution = tuple(meta["resolution"])
        identity = meta.get("identity")
        residual = stage_image(planes, RESIDUAL, variance=True)  # None before the indirect stage
        return cls(stages, ao, aovs(""), aovs("var."), settings, meta["scene"], resolution, identity, source=source,
                   residual_variance=residual)  # fmt: skip


ONE_BOUNCE_SEED = 1 << 16  # seed k of the one-bounce pass draws from PCG32 seed ONE_BOUNCE_SEED + k


@dataclass(frozen=True)
class StageRender:
    """The Mitsuba render that defines a reference stage: the expectation of the radiance of the scene under
    ``isolate`` at ``max_depth``, less, with ``less_depth``, that of the same isolation at ``less_depth`` (the light
    of the paths whose depth lies in between)."""

    isolate: Isolate
    max_depth: int
    less_depth: int | None = None

    def render(self, scene: Scene, folder: Path, spp: int, seeds: int, meshes=None) -> Reference:
        """That render (or difference) over ``seeds`` seeds of ``spp`` samples (:func:`offline.render.render`)."""
        return path_trace(scene, folder, spp, seeds, self.max_depth, self.isolate, meshes, self.less_depth)


def stages(scene: Scene, folder: Path, max_depth: int) -> dict[str, StageRender]:
    """Each reference stage as the Mitsuba render that defines it (module docstring). The reference renders the
    radiance so; the others are their expectations, estimated in one pass by :mod:`offline.one_bounce`
    (tests/test_offline.py renders each so and compares): ``indirect`` is the difference of the renders at depth 3
    and 2, the paths with one more vertex than direct light."""
    fog = scene.fog is not None
    attenuating = 0.0 if fog else None  # the fog's albedo when it attenuates but does not scatter
    out = {RADIANCE: StageRender(Isolate(), max_depth)}
    for key in emitters(scene, folder):
        out[direct(key)] = StageRender(Isolate(lights=(key,), fog_albedo=attenuating), 2)
    if fog:
        out[FOG] = StageRender(Isolate(bsdf=BLACK, hide_emitters=True), 2)
    out[INDIRECT] = StageRender(Isolate(fog_albedo=attenuating), 3, less_depth=2)
    return out


def render_reference(
    scene: Scene,
    settings: ReferenceSettings = ReferenceSettings(),
    folder: Path = Path("."),
    source: str = "scene",
    on_progress: Progress = silent,
    on_plan: Callable[[pilot.RenderPlan], None] | None = None,
    max_hours: float | None = None,
    memory_limit: int | None = None,
    executor: Executor | None = None,
) -> ReferenceSet:
    """The reference set of ``scene`` (``source`` names it in errors; ``folder`` holds its sidecars): refused by
    field first when unsupported (:mod:`offline.support`), then meshed (cached; a job estimated above
    ``memory_limit`` bytes, default the memory available, is refused) and rendered at instant ``settings.time``
    (:meth:`Scene.at`) and ``settings.scale`` × its resolution over ``settings.seeds`` seeds: the radiance of
    ``settings.spp`` samples, every other stage, AO and the AOVs of ``settings.one_bounce_spp`` (0: chosen by the
    pilot, :mod:`offline.pilot`; the set's settings hold the count used). Before the first pass, ``on_plan`` gets
    the :class:`offline.pilot.RenderPlan`; an estimate above ``max_hours`` is refused. ``on_progress(task, done,
    total)`` after each mesh and each stage. With an ``executor`` (:class:`shared_scene.executors.Executor`), the
    seeds are spread over its workers (:func:`render_seeds`) and merged here: the same seeds give the same set, bit
    for bit."""
    timing: dict[str, float] = {}
    prepared = prepare(scene, settings, folder, source, on_progress, memory_limit, timing)
    with _clock(timing, "pilot_s"):
        plan = pilot.measure(prepared.mi_scene, prepared.surfaces, prepared.scene, settings, prepared.brushes)
    if on_plan is not None:
        on_plan(plan)
    plan.require_within(max_hours)
    settings = plan.settings
    prepared = dataclasses.replace(prepared, settings=settings)
    task = (
        f"rendering the radiance x {settings.seeds} seeds x {settings.spp} spp and the one-bounce stages x "
        f"{settings.one_bounce_spp} spp"
    )
    on_progress(task, 0, 1)
    if executor is None:
        passes = prepared.render(range(settings.seeds), timing)
    else:
        with _clock(timing, "workers_s"):
            chunks = [list(range(k, settings.seeds, executor.workers)) for k in range(executor.workers)]
            jobs = [(scene, settings, folder, source, seeds) for seeds in chunks if seeds]
            passes = sorted((p for _, done in executor.map(render_seeds, jobs) for p in done), key=lambda p: p.seed)
    on_progress(task, 1, 1)
    timing["render_s"] = sum(v for k, v in timing.items() if k != "meshes_s")
    return merge_passes(passes, prepared, settings, source, identity(scene.scaled(settings.scale), settings.time),
                        timing)  # fmt: skip


@contextmanager
def _clock(timing: dict, key: str):
    start = time.perf_counter()
    yield
    timing[key] = timing.get(key, 0.0) + time.perf_counter() - start


@dataclass(frozen=True)
class SeedPass:
    """One seed of a reference set: its radiance image and its one-bounce estimates."""

    seed: int
    radiance: np.ndarray
    one_bounce: OneBounce


@dataclass(frozen=True)
class Prepared:
    """A scene ready to render at one instant and scale: its meshes and Mitsuba scenes (the radiance's, and the
    surfaces' for the one-bounce pass, without the fog box)."""

    scene: Scene
    meshes: dict
    mi_scene: object
    surfaces: object
    settings: ReferenceSettings

    @property
    def brushes(self) -> tuple:
        """The brushes of its splats (:func:`offline.translate.splat_brushes`)."""
        return splat_brushes(self.meshes)

    def render(self, seeds, timing: dict | None = None) -> list[SeedPass]:
        """The passes of ``seeds`` (seed k of the radiance, seed ONE_BOUNCE_SEED + k of the one-bounce pass), their
        seconds added to ``timing`` (``radiance_s``, ``one_bounce_s``)."""
        s, timing = self.settings, {} if timing is None else timing
        count, brushes = s.one_bounce_spp, self.brushes
        if count == 0:
            raise ValueError("Prepared.render: the one-bounce count is chosen by the pilot first (render_reference)")
        with _clock(timing, "radiance_s"):
            radiance = [render_seed(self.mi_scene, s.spp, k) for k in seeds]
        with _clock(timing, "one_bounce_s"):
            bounce = [
                render_one_bounce(self.surfaces, self.scene, count, s.ao_distance, ONE_BOUNCE_SEED + k, brushes)
                for k in seeds
            ]
        return [SeedPass(k, r, b) for k, r, b in zip(seeds, radiance, bounce, strict=True)]


def splats_mesh(model, camera, folder, source) -> ModelMesh:
    """A loose model's splats (:func:`offline.splats.splat_mesh`) as a :class:`ModelMesh`, its brush's texture read
    from ``folder``."""
    mesh, albedo, roughness, normals, uv, squares, _ = splat_mesh(model, camera)
    brush = brush_of(model.style, folder, source)
    return ModelMesh(mesh, albedo, roughness, normals=normals, uv=uv, brush=brush, squares=squares)


def prepare(scene, settings, folder, source, on_progress=silent, memory_limit=None, timing=None) -> Prepared:
    """``scene`` at ``settings.time`` and ``settings.scale``, checked, meshed and built for Mitsuba."""
    timing = {} if timing is None else timing
    scene = scene.at(settings.time)
    require_supported(scene, folder, source)
    scene = scene.scaled(settings.scale)
    meshes = {}
    for i, m in enumerate(scene.models):
        on_progress(f"meshing {m.name}", i, len(scene.models))
        with _clock(timing, "meshes_s"):
            meshes[m.name] = (
                model_mesh(m, factor=settings.mesh_factor, memory_cap=memory_limit)
                if m.style is None
                else splats_mesh(m, scene.camera, folder, source)
            )
    on_progress("meshing", len(scene.models), len(scene.models))
    # Mitsuba renders the radiance; every other stage comes from one pass of offline.one_bounce through a scene
    # without the fog box (its fog is in closed form), which is the same scene when there is no box and no splats
    # (whose one-bounce shapes carry no mask: offline.opacity passes them).
    with _clock(timing, "scenes_s"):
        boxed = scene.fog is not None and scene.fog.bounds is not None
        splats = any(m.style is not None for m in scene.models)
        shapes = instance_shapes(scene, meshes) if boxed else None  # no media on them
        mi_scene = mitsuba_scene(scene, folder, meshes, settings.spp, max_depth=settings.max_depth, shapes=shapes)
        no_box = scene.model_copy(update={"fog": None})
        if boxed or splats:
            unmasked = instance_shapes(scene, meshes, masked=False) if splats else shapes
            surfaces = mitsuba_scene(no_box, folder, meshes, settings.spp, max_depth=1, shapes=unmasked)
        else:
            surfaces = mi_scene
    return Prepared(scene, meshes, mi_scene, surfaces, settings)


def render_seeds(job) -> list[SeedPass]:
    """The passes of some seeds of a reference set where an executor put them: ``job`` is (scene, settings, folder,
    source, seeds); the scene is prepared there (meshes from that host's cache)."""
    scene, settings, folder, source, seeds = job
    return prepare(scene, settings, folder, source).render(seeds)


def merge_passes(passes: list[SeedPass], prepared: Prepared, settings, source, what: dict, timing) -> ReferenceSet:
    """The reference set of the passes of every seed, in seed order: each stage's mean and the variance of that mean
    (:func:`offline.render.mean_and_variance`), and the variance of the residual's mean from each seed's residual
    (its radiance less its one-bounce stages: independent seeds, so the spread over the seeds holds both noises)."""
    spp, count, runs = settings.spp, settings.one_bounce_spp, [p.one_bounce for p in passes]
    per_seed = [r.stages() for r in runs]
    refs = {RADIANCE: mean_and_variance([p.radiance for p in passes], spp)}
    refs.update({name: mean_and_variance([seed[name] for seed in per_seed], count) for name in per_seed[0]})
    residuals = [p.radiance - sum(seed.values()) for p, seed in zip(passes, per_seed, strict=True)]
    residual = mean_and_variance(residuals, spp)
    ao = mean_and_variance([r.ao for r in runs], count)
    aovs, aov_variance = aov_mean_and_variance([r.aovs for r in runs], count)
    return ReferenceSet(
        refs, ao, aovs, aov_variance, settings, source, prepared.scene.camera.resolution, what, prepared.meshes, timing,
        residual_variance=residual.variance,
    )  # fmt: skip

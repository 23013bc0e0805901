"""Independent realtime runs of one frame: the points built once, then one splat per seed.

Run k of ``runs`` uses seed ``seed + k``; everything else is shared, so the runs differ only by the random choices
(jitter, russian roulette, lens samples) and their spread is the approximation's noise (:mod:`comparisons`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.identity import identity
from shared_scene.imageio import exr_plane, stage_prefix
from shared_scene.scene import Scene

from .frame.ao import ScreenView, ambient_occlusion
from .frame.environment import environment_light
from .frame.fog import Medium, fog_layer
from .frame.shading import direct_light
from .frame.shadows import light_maps, visibilities, visibility_planes
from .frame.sky import sky_of
from .frame.sky_probes import sky_probes
from .frame.surface import Surface, to_numpy
from .frame.voxels import voxel_cascades
from .gbuffer import GBuffer
from .lod import ModelPoints, build_lods
from .settings import FrameSettings
from .splat import SplatScene, splat
from .stage_times import StageTimes

_m = array_module()
Float, Array3f = _m.Float, _m.Array3f

VISIBILITY = "V.light_"  # EXR plane of a light's visibility: V.light_<i>


@dataclass(frozen=True)
class Frames:
    """``runs`` gbuffers of one frame, each run's light layers (:func:`light_layers`: ``radiance``,
    ``direct.light_<i>``, ``direct.environment``, ``fog`` as (H, W, 3), ``AO`` as (H, W); none with lighting off)
    and what ``frame.json`` records of them (:func:`frame_meta`, and ``timing_ms``: per run, the milliseconds of
    each stage, :mod:`realtime.stage_times`; the first run's include kernel compilation)."""

    runs: list[GBuffer]
    meta: dict
    source: str = "the realtime frames"  # where they are from, for messages (a folder once read back)
    layers: list[dict[str, np.ndarray]] = field(default_factory=list)
    visibility: list[dict[int, np.ndarray]] = field(default_factory=list)  # per run: light index -> (H, W) in [0, 1]

    def channels(self) -> list[dict[str, np.ndarray]]:
        """Each run's EXR planes: the gbuffer's, then ``R G B`` (radiance), ``<layer>.R …`` of every other light
        layer, ``AO``, and each shadowed light's visibility ``V.light_<i>``."""
        out = []
        for k, gb in enumerate(self.runs):
            planes = gb.channels()
            for name, image in (self.layers[k] if self.layers else {}).items():
                if image.ndim == 2:
                    planes[name] = exr_plane(image)
                    continue
                planes.update({f"{stage_prefix(name)}{c}": exr_plane(image[..., i]) for i, c in enumerate("RGB")})
            for light, v in (self.visibility[k] if self.visibility else {}).items():
                planes[f"{VISIBILITY}{light}"] = exr_plane(v)
            out.append(planes)
        return out


def build_points(scene: Scene) -> dict[str, ModelPoints]:
    """Every model's LOD point clouds."""
    return {m.name: build_lods(m) for m in scene.models}


def render_frames(
    scene: Scene,
    settings: FrameSettings = FrameSettings(),
    runs: int = 1,
    seed: int = 0,
    frame: int = 0,
    points: SplatScene | None = None,
    folder: Path = Path("."),
) -> Frames:
    """``runs`` gbuffers of frame ``frame``, the scene at its instant ``frame · frame_dt`` (:meth:`Scene.at`),
    seeds ``seed`` … ``seed + runs - 1``, splatted from ``points`` (built from the scene at that instant when not
    given), and with lighting each run's light layers (:func:`light_layers`); an environment map is read from
    ``folder``."""
    t = frame * settings.frame_dt
    original, scene = scene, scene.at(t)  # what is drawn is the instant; the record names the scene asked for
    if points is None:
        points = SplatScene.of(build_points(scene))
    medium = Medium.of(scene, t) if settings.lighting and settings.fog else None
    sky = sky_of(scene, folder) if settings.lighting and settings.ao else None
    gbuffers, layers, seen, timing = [], [], [], []
    for k in range(runs):
        times = StageTimes()
        with times("splat"):
            gbuffers.append(splat(points, scene, settings, seed + k, frame))
        if settings.lighting:
            run_layers, planes = light_layers(
                gbuffers[-1], points, scene, settings, sky, medium, seed + k, frame, times
            )
            layers.append(layer_images(run_layers, gbuffers[-1].shape))
            seen.append(planes)
        gbuffers[-1] = gbuffers[-1].without_device()
        timing.append(times.ms)
    meta = frame_meta(original, points, settings, seed, runs, frame)
    return Frames(gbuffers, {**meta, "timing_ms": timing}, layers=layers, visibility=seen if any(seen) else [])


def light_layers(gb, points, scene, settings, sky, medium, seed: int, frame: int, times: StageTimes):
    """One run's light layers as device images over its H·W pixels (Array3f, ``AO`` a Float: :func:`layer_images`
    reads them back), and each shadowed light's visibility plane:

    - ``direct.light_<i>``: each light's direct light with its shadow maps' visibility (:mod:`.frame.shading`);
    - with ``ao``: ``AO`` and ``direct.environment``, the sky's light through AO rays, voxel cascades and the split
      sum, and the sky behind empty pixels (:mod:`.frame.ao`, :mod:`.frame.environment`);
    - in fog: ``fog``, the single scattering (:mod:`.frame.fog`);
    - ``radiance``: their sum."""
    with times("surface"):
        surface = Surface.of(gb)
    drawn = surface.count > 0  # with nothing drawn, only the sky and the fog remain
    maps = light_maps(points, scene, settings, seed, frame, times) if settings.shadows else {}
    visibility = visibilities(surface, maps, settings, seed, frame, times) if drawn else {}
    with times("shading"):
        images = direct_light(surface, scene, visibility, medium) if drawn else _dark(scene, surface)
    cascades = None
    sky_fog = sky is not None and sky.emits and medium is not None
    if sky is not None:
        if settings.ao_trace != "zbuffer" or sky_fog:
            with times("ao.voxels"):
                cascades = voxel_cascades(
                    points, scene, settings.ao_cascades, settings.ao_cascade_size, settings.ao_distance,
                    frame * settings.frame_dt,
                )  # fmt: skip
        occlusion = None
        with times("ao"):
            images["AO"] = dr.zeros(Float, surface.shape[0] * surface.shape[1])
            if drawn:
                view = ScreenView.of(surface, scene, settings, seed, frame)
                far = cascades if settings.ao_trace != "zbuffer" else None
                occlusion = ambient_occlusion(surface, view, settings, far, sky, medium, seed, frame)
                images["AO"] = surface.image(occlusion.ao)
        if sky.emits:
            with times("environment"):
                env = environment_light(surface, scene, sky, occlusion, medium, settings, seed, frame)
                images["direct.environment"] = env
                images["radiance"] = images["radiance"] + env
    if medium is not None:
        probes = None
        if sky_fog:
            with times("fog.sky_probes"):
                probes = sky_probes(scene, medium, sky, cascades, settings, seed, frame)
        with times("fog"):
            images["fog"] = fog_layer(surface, scene, medium, settings, maps, seed, frame, probes)
            images["radiance"] = images["radiance"] + images["fog"]
            dr.eval(images["radiance"])
    planes = {}
    if drawn and visibility:
        with times("shadow.planes"):
            planes = visibility_planes(visibility, surface)
    return images, planes


def layer_images(images: dict, shape: tuple[int, int]) -> dict[str, np.ndarray]:
    """:func:`light_layers`' device images read back: (H, W, 3), and ``AO`` (H, W)."""
    return {name: to_numpy(v, shape) for name, v in images.items()}


def _dark(scene: Scene, surface: Surface) -> dict:
    """Every light's layer and the radiance as black device images (nothing drawn)."""
    black = dr.zeros(Array3f, surface.shape[0] * surface.shape[1])
    return {**{f"direct.light_{k}": black for k in range(len(scene.lights))}, "radiance": black}


def instance_voxels(scene: Scene, points: SplatScene) -> list[float]:
    """Each instance's level-0 voxel size in world units (its model's voxel times its scale): the unit of depth
    errors."""
    return [points.voxel0[i.model] * i.scale for i in scene.instances]


def frame_meta(scene: Scene, points: SplatScene, settings: FrameSettings, seed: int, runs: int, frame: int) -> dict:
    """What ``frame.json`` records: the runs, the frame, its seeds and settings, :func:`instance_voxels`, and the
    identity of what was rendered (:mod:`shared_scene.identity`)."""
    return {
        "runs": runs,
        "resolution": list(scene.camera.resolution),
        "frame": frame,
        "seeds": [seed + k for k in range(runs)],
        "settings": settings.as_dict(),
        "instance_voxel": instance_voxels(scene, points),
        "identity": identity(scene, frame * settings.frame_dt),
    }

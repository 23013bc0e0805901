"""A claybench scene as a Mitsuba 3 scene: the same camera, lights, environment, fog, geometry and material.

Material (the one BSDF of the project; the realtime shader must reproduce it): Mitsuba's ``principled`` with
``metallic = 0``, ``specular = 0.5`` (F0 = 0.04), ``base_color`` = the field's albedo and ``roughness`` = the field's
roughness, both per vertex through ``mesh_attribute`` (``vertex_albedo``, ``vertex_roughness``).
Lights and the environment: each record's own ``emitter`` (:mod:`shared_scene.lights`: sun → ``directional``,
spot → ``spot``, point → ``point``; ``constant``, ``envmap``, or the gradient sky baked into a lat-long bitmap; a
black environment is left out). Fog: a ``homogeneous`` medium (σt = σs + σa,
albedo σs / σt, Henyey–Greenstein g) filling space, or a box of it; either makes the integrator ``volpath``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mitsuba as mi
import numpy as np

from shared_scene.errors import ClaybenchError
from shared_scene.layers import ENVIRONMENT, light_key
from shared_scene.motion import instance_pose
from shared_scene.scene import Camera, Scene
from shared_scene.splat_brush import Brush, brush_index, scene_brushes

from .mesh import Mesh, MeshError
from .splats import Squares, brush_bitmap, splat_bsdf
from .support import INSIDE, camera_fog_side, require_supported
from .variant import mitsuba_variant

PRINCIPLED = {
    "type": "principled",
    "base_color": {"type": "mesh_attribute", "name": "vertex_albedo"},
    "roughness": {"type": "mesh_attribute", "name": "vertex_roughness"},
    "metallic": 0.0,
    "specular": 0.5,
}


def sensor(camera: Camera, spp: int, seed: int = 0) -> dict:
    """The Mitsuba sensor of ``camera`` (a ``load_dict`` dictionary)."""
    mitsuba_variant()
    w, h = camera.resolution
    out = {
        "type": "perspective" if camera.type == "pinhole" else "thinlens",
        "fov": camera.fov_y,
        "fov_axis": "y",
        "near_clip": camera.near_clip,
        "far_clip": camera.far_clip,
        "to_world": mi.ScalarTransform4f().look_at(origin=camera.position, target=camera.target, up=camera.up),
        "film": {"type": "hdrfilm", "width": w, "height": h, "rfilter": {"type": "box"}, "pixel_format": "rgb"},
        "sampler": {"type": "independent", "sample_count": spp, "seed": seed},
    }
    if camera.type == "thin_lens":
        out.update(aperture_radius=camera.aperture_radius, focus_distance=camera.focus_distance)
    return out


def emitters(scene: Scene, folder: Path) -> dict:
    """The Mitsuba emitters of the scene's lights and environment, by emitter key (:mod:`shared_scene.layers`)."""
    mitsuba_variant()
    out = {light_key(i): light.emitter() for i, light in enumerate(scene.lights)}
    environment = scene.environment.emitter(folder)
    if environment is not None:
        out[ENVIRONMENT] = environment
    return out


def medium(scene: Scene) -> dict | None:
    fog = scene.fog
    if fog is None:
        return None
    sigma_t = fog.sigma_s + fog.sigma_a
    return {
        "type": "homogeneous",
        "sigma_t": sigma_t,
        "albedo": fog.sigma_s / sigma_t if sigma_t > 0 else 0.0,
        "phase": {"type": "hg", "g": fog.g},
    }


@dataclass(frozen=True)
class ModelMesh:
    """A model's mesh with the exact field's material at its vertices."""

    mesh: Mesh
    albedo: np.ndarray  # (V, 3) linear
    roughness: np.ndarray  # (V,)
    error: MeshError | None = None  # geometric error against the exact field, measured when it was built
    # A loose model's splats (offline.splats): the seeds' normals and the squares' texture coordinates per vertex,
    # and their brush; None for a surface.
    normals: np.ndarray | None = None  # (V, 3)
    uv: np.ndarray | None = None  # (V, 2)
    brush: Brush | None = None
    squares: Squares | None = None  # their squares, whose corners a facing model's instance poses anew


def mitsuba_mesh(
    name: str, vertices: np.ndarray, model_mesh: ModelMesh, bsdf, exterior=None, normals=None, brushes=None
) -> mi.Mesh:
    """An ``mi.Mesh`` carrying ``vertex_albedo`` and ``vertex_roughness`` for the BSDF's ``mesh_attribute``s, and a
    splat model's ``normals`` (posed) and texture coordinates; with ``brushes`` (the scene's,
    :func:`shared_scene.splat_brush.scene_brushes`), ``face_brush`` too (:mod:`offline.opacity`: 1 + the brush's
    index, 0 for a surface)."""
    mitsuba_variant()
    props = mi.Properties()
    props["bsdf"] = bsdf
    if exterior is not None:
        props["exterior"] = exterior
    faces = model_mesh.mesh.faces
    splat = model_mesh.uv is not None
    shape = mi.Mesh(
        name, vertex_count=len(vertices), face_count=len(faces), props=props, has_vertex_normals=splat,
        has_vertex_texcoords=splat,
    )  # fmt: skip
    shape.add_attribute("vertex_albedo", 3, mi.Float(np.ascontiguousarray(model_mesh.albedo, np.float32).ravel()))
    shape.add_attribute("vertex_roughness", 1, mi.Float(np.ascontiguousarray(model_mesh.roughness, np.float32)))
    if brushes is not None:
        index = 1 + brush_index(brushes, model_mesh.brush) if splat else 0
        shape.add_attribute("face_brush", 1, mi.Float(np.full(len(faces), index, dtype=np.float32)))
    params = mi.traverse(shape)
    params["vertex_positions"] = mi.Float(np.ascontiguousarray(vertices, dtype=np.float32).ravel())
    params["faces"] = mi.UInt32(np.ascontiguousarray(faces, dtype=np.uint32).ravel())
    if splat:
        params["vertex_normals"] = mi.Float(np.ascontiguousarray(normals, dtype=np.float32).ravel())
        params["vertex_texcoords"] = mi.Float(np.ascontiguousarray(model_mesh.uv, dtype=np.float32).ravel())
    params.update()
    return shape


def integrator(scene: Scene, max_depth: int, hide_emitters: bool = False) -> dict:
    """The path tracer of ``scene`` as a ``load_dict`` dictionary: ``volpath`` with fog or with a loose model's
    splats, else ``path``. Mitsuba's ``path`` counts a pass through a ``mask`` as a bounce (measured: 8 layers of
    α = 0.3 under a white sky give 0.222 at depth 4 and 0.350 at 40), ``volpath`` does not (0.382 at both), so
    splats leave ``max_depth`` to the light's own bounces."""
    splats = any(m.style is not None for m in scene.models)
    return {
        "type": "volpath" if scene.fog is not None or splats else "path",
        "max_depth": max_depth,
        "hide_emitters": hide_emitters,
    }


@dataclass(frozen=True)
class Isolate:
    """What a per-stage reference keeps of the scene.

    ``lights``: emitter keys of :func:`emitters` to keep (None: all); ``bsdf``: a BSDF for every surface instead of
    the project's; ``fog_albedo``: the medium's single-scattering albedo instead of σs / σt (0 keeps only its
    attenuation); ``hide_emitters``: camera rays do not see emitters (the environment) directly.
    """

    lights: tuple[str, ...] | None = None
    bsdf: dict | None = None
    fog_albedo: float | None = None
    hide_emitters: bool = False


def instance_shapes(
    scene: Scene, meshes: dict[str, ModelMesh], bsdf: dict = PRINCIPLED, exterior=None, masked: bool = True
) -> dict[str, mi.Mesh]:
    """One ``mi.Mesh`` per instance (``instance_<i>``) at its t = 0 pose, all with one ``bsdf`` (a ``load_dict``
    dictionary) and the ``exterior`` medium (the fog when it fills all space); a loose model's splats with their
    brush's colour in the BSDF (:func:`offline.splats.splat_bsdf`), under a ``mask`` of its opacity when ``masked``,
    else unmasked and every shape carrying ``face_brush`` for :mod:`offline.opacity`. Mitsuba scenes of the same
    surfaces may share them, and so build them once."""
    mitsuba_variant()
    plain = mi.load_dict(bsdf)
    brushes = splat_brushes(meshes)
    drawn = {m.brush.name: m.brush for m in meshes.values() if m.brush is not None}.values()
    if masked:
        looks = {b.name: {"type": "mask", "opacity": brush_bitmap(b), "bsdf": splat_bsdf(bsdf, b)} for b in drawn}
    else:
        looks = {b.name: splat_bsdf(bsdf, b) for b in drawn}
    looks = {name: mi.load_dict(look) for name, look in looks.items() if look is not bsdf}
    shapes = {}
    for i, inst in enumerate(scene.instances):
        mm = meshes[inst.model]
        pose = instance_pose(inst, 0.0)
        normals = None if mm.normals is None else mm.normals @ pose.rotation.T
        chosen = looks.get(mm.brush.name, plain) if mm.brush is not None else plain
        tagged = brushes if brushes and not masked else None
        local = mm.mesh.vertices if mm.squares is None else mm.squares.vertices(pose.rotation)
        shapes[f"instance_{i}"] = mitsuba_mesh(f"instance_{i}", pose.apply(local), mm, chosen, exterior, normals,
                                               tagged)  # fmt: skip
    return shapes


def splat_brushes(meshes: dict[str, ModelMesh]) -> tuple:
    """The brushes of the scene whose meshes are ``meshes`` (:func:`shared_scene.splat_brush.scene_brushes`), or ()
    without splats."""
    drawn = [m.brush for m in meshes.values() if m.brush is not None]
    return scene_brushes(drawn) if drawn else ()


def mitsuba_scene(
    scene: Scene,
    folder: Path,
    meshes: dict[str, ModelMesh],
    spp: int,
    max_depth: int = 8,
    isolate: Isolate = Isolate(),
    shapes: dict[str, mi.Mesh] | None = None,
) -> mi.Scene:
    """The Mitsuba scene of ``scene`` with one mesh per instance, path traced (``volpath`` with fog); render it with
    ``mi.render(..., seed=k)`` for independent seeds. Raises :class:`SceneError` for what :mod:`offline.support`
    rules out. Surfaces carry no media of their own: volpath keeps the medium a ray is in across them, and only the
    fog box's faces change it. ``shapes``: :func:`instance_shapes` already built for these surfaces, their BSDF and
    their medium (default: built here)."""
    require_supported(scene, folder, "scene")
    mitsuba_variant()
    fog = medium(scene)
    if fog is not None and isolate.fog_albedo is not None:
        fog = {**fog, "albedo": isolate.fog_albedo}
    fog_obj = mi.load_dict(fog) if fog else None
    everywhere = scene.fog is not None and scene.fog.bounds is None
    lights = emitters(scene, folder)
    if isolate.lights is not None:
        lights = {k: v for k, v in lights.items() if k in isolate.lights}
    doc: dict = {
        "type": "scene", "integrator": integrator(scene, max_depth, isolate.hide_emitters),
        "sensor": sensor(scene.camera, spp), **lights,
    }  # fmt: skip
    if camera_fog_side(scene) == INSIDE:
        doc["sensor"]["medium"] = fog_obj
    if shapes is None:
        shapes = instance_shapes(scene, meshes, isolate.bsdf or PRINCIPLED, fog_obj if everywhere else None)
    doc.update(shapes)
    if scene.fog is not None and not everywhere:
        lo, hi = np.asarray(scene.fog.bounds.min), np.asarray(scene.fog.bounds.max)
        doc["fog_box"] = {
            "type": "cube",
            "to_world": mi.ScalarTransform4f().translate(((lo + hi) / 2).tolist()).scale(((hi - lo) / 2).tolist()),
            "bsdf": {"type": "null"},
            "interior": fog_obj,
        }
    try:
        return mi.load_dict(doc)
    except RuntimeError as exc:  # Mitsuba's loader reports every failure so (an unreadable bitmap, a bad value)
        raise ClaybenchError(f"Mitsuba could not load the scene: {str(exc).strip().splitlines()[-1]}") from None

"""Dual contouring keeps sharp edges: on the true edges in the mesh, and in the rendered ground truth against Mitsuba's
native cube."""

from __future__ import annotations

from pathlib import Path

import mitsuba as mi
import numpy as np
import pytest

from offline import render
from offline.mesh import exact_samples, mesh_error, surface_nets, unmatched_edges
from offline.translate import ModelMesh, emitters, sensor
from offline.variant import mitsuba_variant
from shared_scene.camera import CameraFrame
from shared_scene.field import EditTable, evaluate
from shared_scene.lights import ConstantEnvironment, Sun
from shared_scene.primitives import Cuboid, Pyramid, rotation_matrix
from shared_scene.scene import Camera, Instance, Model, Scene

mitsuba_variant()

TILT = (0.86, 0.21, 0.41, 0.22)  # a rotation (w, x, y, z) that puts no edge along a grid axis
SHIFT = (0.031, -0.017, 0.012)
HALF = np.array([0.4, 0.3, 0.35])


def rotation(q) -> np.ndarray:
    """The 3×3 matrix of quaternion ``q`` (w, x, y, z)."""
    r = rotation_matrix(np.array(q))
    return r[0] if r.ndim == 3 else r


def cube_edges(half: np.ndarray, n: int = 30) -> np.ndarray:
    """Points along the 12 edges of the box ``[-half, half]``, corners left out."""
    t = np.linspace(-1, 1, n + 2)[1:-1]
    out = []
    for a in range(3):
        b, c = (a + 1) % 3, (a + 2) % 3
        for sb in (-1, 1):
            for sc in (-1, 1):
                p = np.zeros((n, 3))
                p[:, a], p[:, b], p[:, c] = t * half[a], sb * half[b], sc * half[c]
                out.append(p)
    return np.concatenate(out)


def pyramid_edges(half_base: float, height: float, n: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """Points along the pyramid's 4 base edges and its 4 side edges (ends left out)."""
    b = half_base
    base = np.array([[b, 0, b], [b, 0, -b], [-b, 0, -b], [-b, 0, b]])
    apex = np.array([0.0, height, 0.0])
    t = np.linspace(0, 1, n + 2)[1:-1, None]
    bottom = np.concatenate([base[i] + (base[(i + 1) % 4] - base[i]) * t for i in range(4)])
    sides = np.concatenate([base[i] + (apex - base[i]) * t for i in range(4)])
    return bottom, sides


def rowdot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", u, v)


def distance_to_mesh(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(P,) exact distance from each point to the nearest triangle, brute force (closest point on the plane inside
    the triangle, else on its edges)."""
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    ab, ac = b - a, c - a
    n = np.cross(ab, ac)
    nn = np.maximum(rowdot(n, n), 1e-300)
    d00, d01, d11 = rowdot(ab, ab), rowdot(ab, ac), rowdot(ac, ac)
    den = np.maximum(d00 * d11 - d01**2, 1e-300)
    out = np.empty(len(points))
    for k, x in enumerate(points):
        height = rowdot(x - a, n) / nn
        q = x - a - height[:, None] * n
        d20, d21 = rowdot(q, ab), rowdot(q, ac)
        v, w = (d11 * d20 - d01 * d21) / den, (d00 * d21 - d01 * d20) / den
        inside = (v >= 0) & (w >= 0) & (v + w <= 1)
        best = np.where(inside, np.abs(height) * np.sqrt(nn), np.inf)
        for s, e in ((a, b), (b, c), (c, a)):
            se = e - s
            t = np.clip(rowdot(x - s, se) / np.maximum(rowdot(se, se), 1e-300), 0, 1)
            best = np.minimum(best, np.linalg.norm(x - (s + t[:, None] * se), axis=-1))
        out[k] = best.min()
    return out


def mesh_of(edit, resolution: int = 32, features: bool = True):
    model = Model(name="solid", edits=(edit,), resolution=resolution)
    table = EditTable.of(model.edits)
    field, _ = evaluate(model, resolution, table=table)
    return field, table, surface_nets(field, table, features=features)


def test_a_tilted_cube_keeps_its_edges_corners_and_flat_faces():
    field, table, mesh = mesh_of(Cuboid(half_extents=tuple(HALF), rotation=TILT, translation=SHIFT))
    h, r = field.voxel_size, rotation(TILT)
    assert unmatched_edges(mesh.faces) == 0
    edges = cube_edges(HALF) @ r.T + np.array(SHIFT)
    distance = distance_to_mesh(edges, mesh.vertices, mesh.faces) / h
    assert np.percentile(distance, 99) < 0.01 and distance.max() < 0.05  # the worst: a sample by a corner
    # Surface nets bevels the same edges by a third of a voxel: the figure above is the features' doing.
    _, _, bevelled = mesh_of(Cuboid(half_extents=tuple(HALF), rotation=TILT, translation=SHIFT), features=False)
    assert np.median(distance_to_mesh(edges[::10], bevelled.vertices, bevelled.faces)) > 0.2 * h
    # The faces lie in the six face planes, with that face's normal: all but a few folds at corners, within 1°.
    tri = mesh.vertices[mesh.faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = 0.5 * np.linalg.norm(normal, axis=-1)
    normal /= np.maximum(2 * area[:, None], 1e-300)
    local = (tri.mean(1) - np.array(SHIFT)) @ r
    face_axis = np.argmax(np.abs(local) / HALF, axis=-1)  # the face plane the centroid lies on
    true = r[:, face_axis].T * np.sign(local[np.arange(len(local)), face_axis])[:, None]
    angle = np.degrees(np.arccos(np.clip(rowdot(normal, true), -1, 1)))

    assert area[angle > 1].sum() < 5e-3 * area.sum()  # measured: 0.25 %, 104 of 6,292 faces
    # mesh_error reports the edge faces apart: there, the bevel's error is several times the features'.
    err, bevel = mesh_error(field, table, mesh), mesh_error(field, table, bevelled)
    assert err.edge_faces > 0 and bevel.edge_faces > 0
    assert err.edge_normal_mean_deg < 0.5 * bevel.edge_normal_mean_deg and err.normal_p99_deg < 0.01


def test_a_tilted_pyramid_keeps_its_edges():
    """Side edges (between the slanted faces, 110° apart) and base edges (an acute 60° wedge, thinner than a voxel
    near its rim, where the grid's samples miss parts of it)."""
    edit = Pyramid(half_base=0.5, height=0.7, rotation=TILT, translation=SHIFT)
    field, table, mesh = mesh_of(edit)
    h, r = field.voxel_size, rotation(TILT)
    bottom, sides = (p @ r.T + np.array(SHIFT) for p in pyramid_edges(0.5, 0.7))
    side, base = (distance_to_mesh(p, mesh.vertices, mesh.faces) / h for p in (sides, bottom))
    assert np.percentile(side, 95) < 0.01 and side.max() < 0.25
    assert np.percentile(base, 95) < 0.01 and base.max() < 0.25
    _, _, bevelled = mesh_of(edit, features=False)
    assert np.median(distance_to_mesh(sides[::10], bevelled.vertices, bevelled.faces)) > 0.1 * h


def model_mesh_of(model: Model, features: bool) -> ModelMesh:
    resolution = round(2 * model.sampled_resolution())
    table = EditTable.of(model.edits)
    field, _ = evaluate(model, resolution, table=table)
    mesh = surface_nets(field, table, features=features)
    _, albedo, roughness = exact_samples(field, table, mesh.vertices)[0]
    return ModelMesh(mesh, albedo, roughness)


GREY, ROUGH = (0.6, 0.6, 0.6), 0.5
CUBE_HALF = 0.3
YAW = (np.cos(np.radians(15)), 0.0, np.sin(np.radians(15)), 0.0)  # 30° about y
GRAZING = Scene(
    models=(
        Model(name="cube", edits=(Cuboid(half_extents=(CUBE_HALF,) * 3, albedo=GREY, roughness=ROUGH),), resolution=10),
        Model(name="slab", edits=(Cuboid(half_extents=(1.2, 0.05, 1.2), albedo=GREY, roughness=ROUGH),), resolution=48),
    ),
    instances=(
        Instance(model="cube", translation=(0.0, CUBE_HALF, 0.0), rotation=YAW),
        Instance(model="slab", translation=(0.0, -0.05, 0.0)),
    ),
    camera=Camera(position=(1.3, 1.1, 1.6), target=(0.0, 0.25, 0.0), fov_y=24, resolution=(64, 48)),
    lights=(Sun(direction=(-0.9, -0.3, -0.35), irradiance=3.0),),
    environment=ConstantEnvironment(radiance=(0.15, 0.15, 0.15)),
)
SPP, SEEDS, DEPTH = 32, 16, 3


def native_grazing() -> tuple[np.ndarray, np.ndarray]:
    """The grazing scene with Mitsuba's own ``cube`` shapes: mean and variance of the mean over the seeds."""
    bsdf = {"type": "principled", "metallic": 0.0, "specular": 0.5, "roughness": ROUGH,
            "base_color": {"type": "rgb", "value": list(GREY)}}  # fmt: skip
    cube = mi.ScalarTransform4f().translate([0.0, CUBE_HALF, 0.0]).rotate([0, 1, 0], 30.0).scale(CUBE_HALF)
    slab = mi.ScalarTransform4f().translate([0.0, -0.05, 0.0]).scale([1.2, 0.05, 1.2])
    doc = {
        "type": "scene", "integrator": {"type": "path", "max_depth": DEPTH}, "sensor": sensor(GRAZING.camera, SPP),
        **emitters(GRAZING, Path(".")),
        "cube": {"type": "cube", "to_world": cube, "bsdf": bsdf},
        "slab": {"type": "cube", "to_world": slab, "bsdf": bsdf},
    }  # fmt: skip
    scene = mi.load_dict(doc)
    images = np.stack([np.asarray(mi.render(scene, spp=SPP, seed=k), dtype=np.float64) for k in range(SEEDS)])
    return images.mean(0), images.var(0, ddof=1) / SEEDS


def edge_pixels() -> np.ndarray:
    """(H, W) the pixels the cube's visible edges cross."""
    points = cube_edges(np.full(3, CUBE_HALF), 200) @ rotation(YAW).T + np.array([0.0, CUBE_HALF, 0.0])
    x, y, _ = CameraFrame.of(GRAZING.camera).project(points)
    w, h = GRAZING.camera.resolution
    mask = np.zeros((h, w), dtype=bool)
    inside = (x >= 0) & (x < w) & (y >= 0) & (y < h)
    mask[y[inside].astype(int), x[inside].astype(int)] = True
    return mask


@pytest.fixture(scope="module")
def grazing():
    return native_grazing(), edge_pixels()


@pytest.mark.parametrize("features", [True, False])
def test_cube_edges_under_a_grazing_sun_match_mitsubas_cube(grazing, features):
    """Every edge pixel of the meshed cube is within the noise of Mitsuba's analytic cube; plain surface nets (the
    case the features fix) is darker there by far more than the noise."""
    (native_mean, native_var), edges = grazing
    meshes = {m.name: model_mesh_of(m, features) for m in GRAZING.models}
    ref = render.render(GRAZING, Path("."), SPP, SEEDS, max_depth=DEPTH, meshes=meshes)
    z = (ref.mean - native_mean) / np.sqrt(ref.variance + native_var + 1e-12)
    # Student's t with 2K - 2 degrees of freedom: |t| > 6 has probability about 1e-5 per channel.
    if features:
        assert np.abs(z[edges]).max() < 6.0
    else:
        assert np.count_nonzero(z[edges].mean(-1) < -6.0) >= 5

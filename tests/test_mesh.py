"""Surface nets of the sparse band: closed, consistently wound, on the exact surface, and traceable by Mitsuba."""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from strategies import models

from offline.mesh import mesh_error, surface_nets, unmatched_edges
from offline.translate import ModelMesh, mitsuba_mesh
from offline.variant import mitsuba_variant
from shared_scene.field import EditTable, evaluate
from shared_scene.field.dual_grid import active_cells
from shared_scene.primitives import Ellipsoid, Torus
from shared_scene.scene import Model

mitsuba_variant()


def build(model, resolution):
    table = EditTable.of(model.edits)
    field, _ = evaluate(model, resolution, table=table)
    return field, table, surface_nets(field, table)


def euler_characteristic(mesh) -> int:
    edges = np.sort(np.concatenate([mesh.faces[:, [0, 1]], mesh.faces[:, [1, 2]], mesh.faces[:, [2, 0]]]), axis=1)
    return len(mesh.vertices) - len(np.unique(edges, axis=0)) + len(mesh.faces)


def volume_and_area(mesh):
    tri = mesh.vertices[mesh.faces]
    volume = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=-1).sum()
    return volume, area


SPHERE = Model(name="sphere", edits=(Ellipsoid(radii=(0.5, 0.5, 0.5), translation=(0.1, -0.2, 0.05)),), resolution=48)


def test_sphere_mesh_is_closed_outward_and_on_the_surface():
    field, table, mesh = build(SPHERE, 48)
    assert unmatched_edges(mesh.faces) == 0
    assert euler_characteristic(mesh) == 2
    volume, area = volume_and_area(mesh)
    assert volume == pytest.approx(4 / 3 * np.pi * 0.5**3, rel=0.01)  # positive: the faces wind outward
    assert area == pytest.approx(4 * np.pi * 0.5**2, rel=0.01)
    err = mesh_error(field, table, mesh)
    assert err.vertex_max < 1e-3  # voxels: the vertices were projected onto the exact surface
    assert err.centroid_max < 0.05 and err.normal_p99_deg < 2.0


def test_torus_has_genus_one():
    torus = Model(name="torus", edits=(Torus(major_radius=0.5, minor_radius=0.2),), resolution=48)
    _, _, mesh = build(torus, 48)
    assert unmatched_edges(mesh.faces) == 0
    assert euler_characteristic(mesh) == 0


CARVED_AWAY = Model(  # found by hypothesis: the union subtracted whole leaves no surface at all
    name="random", edits=(Ellipsoid(), Ellipsoid(), Ellipsoid(op="subtract")), resolution=32
)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(models(max_edits=6))
@example(model=CARVED_AWAY)
def test_random_models_give_closed_consistently_wound_meshes(model):
    """Closed and consistently wound, enclosing a positive volume; empty only where no dual cell has a sign
    change."""
    field, _, mesh = build(model, 32)
    assert unmatched_edges(mesh.faces) == 0
    if len(mesh.faces):
        assert volume_and_area(mesh)[0] > 0
    else:
        assert dr.width(active_cells(field)[0]) == 0


def test_finer_grid_shrinks_the_centroid_error():
    """Flat triangles sag below a curved surface by O(h²): doubling the resolution cuts it well below half."""
    errors = []
    for n in (24, 48):
        field, table, mesh = build(SPHERE, n)
        errors.append(mesh_error(field, table, mesh).centroid_mean * field.voxel_size)
    assert errors[1] < 0.35 * errors[0]


def test_embree_traces_the_mesh_where_the_sphere_is():
    _, _, mesh = build(SPHERE, 48)
    plain = ModelMesh(mesh, np.zeros((len(mesh.vertices), 3)), np.zeros(len(mesh.vertices)))
    shape = mitsuba_mesh("sphere", mesh.vertices, plain, mi.load_dict({"type": "diffuse"}))
    scene = mi.load_dict({"type": "scene", "mesh": shape})
    rng = np.random.default_rng(0)
    target = np.array([0.1, -0.2, 0.05]) + rng.normal(0, 0.15, (500, 3))
    origin = np.array([0.3, 0.4, 3.0])
    d = target - origin
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    ray = mi.Ray3f(mi.Point3f(*np.tile(origin, (500, 1)).T), mi.Vector3f(*d.T))
    si = scene.ray_intersect(ray)
    t = np.asarray(si.t)
    # Analytic hit distance of the same ray with the sphere.
    oc = origin - np.array([0.1, -0.2, 0.05])
    b = d @ oc
    disc = b * b - (oc @ oc - 0.25)
    hit = disc > 0
    t_exact = -b - np.sqrt(np.where(hit, disc, 0))
    clear = np.abs(disc) > 1e-3  # away from grazing rays
    found = np.isfinite(t) & (t < 1e9)
    assert np.array_equal(found[clear], hit[clear])
    voxel = 1.0 / 48
    assert np.abs(t[hit & clear] - t_exact[hit & clear]).max() < 0.05 * voxel


def test_mesh_cache_round_trips_and_is_keyed_by_content(tmp_path, monkeypatch):
    from offline.mesh_cache import cache_path, read_ply
    from offline.render import model_mesh

    monkeypatch.setenv("CLAYBENCH_CACHE", str(tmp_path))
    first = model_mesh(SPHERE)
    path = cache_path(SPHERE, round(2 * SPHERE.sampled_resolution()))
    assert path.is_file()
    again = read_ply(path)
    np.testing.assert_array_equal(again.mesh.vertices, first.mesh.vertices)
    np.testing.assert_array_equal(again.mesh.faces, first.mesh.faces)
    np.testing.assert_array_equal(again.albedo, first.albedo.astype(np.float32))
    cached = model_mesh(SPHERE)  # read back, not rebuilt
    np.testing.assert_array_equal(cached.mesh.faces, first.mesh.faces)
    assert first.error is not None and cached.error == first.error  # measured once, kept beside the PLY
    assert first.error.vertex_max < 1e-3
    moved = SPHERE.model_copy(update={"edits": (SPHERE.edits[0].model_copy(update={"translation": (0, 0, 0)}),)})
    assert cache_path(moved, 96) != cache_path(SPHERE, 96)


@pytest.mark.parametrize("damage", ["truncate", "empty", "nan", "finite", "record"])
def test_a_damaged_cached_mesh_is_rebuilt_with_a_warning(tmp_path, monkeypatch, damage):
    """Each damage is found; ``finite`` moves one vertex by a finite amount, the file still parseable and finite,
    so only the SHA-256 in the record can find it."""
    from offline.mesh_cache import cache_path, record_path
    from offline.render import model_mesh
    from shared_scene.errors import ClaybenchWarning

    monkeypatch.setenv("CLAYBENCH_CACHE", str(tmp_path))
    first = model_mesh(SPHERE)
    path = cache_path(SPHERE, round(2 * SPHERE.sampled_resolution()))
    data = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "empty":
        path.write_bytes(b"")
    elif damage == "nan":
        end = data.index(b"end_header\n") + len(b"end_header\n")
        path.write_bytes(data[:end] + np.float64(np.nan).tobytes() + data[end + 8 :])
    elif damage == "finite":
        end = data.index(b"end_header\n") + len(b"end_header\n")
        x = np.frombuffer(data[end : end + 8], "<f8")[0]
        path.write_bytes(data[:end] + np.float64(x + 1e-3).tobytes() + data[end + 8 :])
    else:
        record_path(path).unlink()
    with pytest.warns(ClaybenchWarning, match=path.name):
        again = model_mesh(SPHERE)
    np.testing.assert_array_equal(again.mesh.vertices, first.mesh.vertices)
    np.testing.assert_array_equal(again.mesh.faces, first.mesh.faces)


def test_meshing_past_the_memory_cap_is_refused_before_it_starts(tmp_path, monkeypatch):
    from offline.render import model_mesh
    from shared_scene.errors import ClaybenchError

    monkeypatch.setenv("CLAYBENCH_CACHE", str(tmp_path))
    with pytest.raises(ClaybenchError, match=r"meshing model 'sphere' at 96\^3 needs about .* MiB, more than"):
        model_mesh(SPHERE, memory_cap=1024)
    assert not any(tmp_path.rglob("*.ply"))

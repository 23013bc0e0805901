"""The built-in scenes: they build, validate, are deterministic, have the stated sizes and content."""

from __future__ import annotations

import numpy as np
import pytest

from shared_scene import builtin, load, save
from shared_scene.lights import GradientSky, Spot, Sun
from shared_scene.primitives import OPERATIONS, PRIMITIVES
from shared_scene.scene import MAX_MODEL_RESOLUTION, Scene

EDIT_RANGES = {
    "tiny": (1, 16),
    "head_1k": (900, 1_100),
    "mech_10k": (9_000, 11_000),
    "head_50k": (45_000, 60_000),
}


def test_names_and_registry():
    assert builtin.names() == [
        "tiny",
        "head_1k",
        "mech_10k",
        "head_50k",
        "instances",
        "default",
        "seq_static",
        "seq_orbit",
        "seq_disocclusion",
        "seq_lion_mouth",
        "seq_loose",
    ]
    for name, b in builtin.BUILTINS.items():
        assert b.name == name
        assert b.description


def test_unknown_name_lists_the_builtins():
    with pytest.raises(KeyError) as info:
        builtin.get("no_such_scene")
    message = str(info.value)
    assert "no_such_scene" in message
    for name in builtin.names():
        assert name in message


@pytest.mark.parametrize("name", builtin.names())
def test_builds_validates_and_is_deterministic(name):
    scene = builtin.get(name)
    assert isinstance(scene, Scene)
    assert builtin.get(name) is scene  # cached
    rebuilt = builtin.BUILTINS[name].build()
    assert rebuilt is not scene
    assert rebuilt == scene  # same bits from the fixed seeds
    for model in scene.models:
        assert model.resolution is not None and 8 <= model.resolution <= MAX_MODEL_RESOLUTION
        assert model.voxel_size is None
        expected_sidecar = f"{model.name}.npz" if len(model.edits) > builtin.SIDECAR_THRESHOLD else None
        assert model.edits_file == expected_sidecar
        lo, hi = model.bounds()
        assert np.all(np.isfinite(lo)) and np.all(hi > lo)


@pytest.mark.parametrize("name", ["tiny", "default", "instances"])
def test_revalidates_from_its_document(name):
    scene = builtin.get(name)
    assert Scene.model_validate(scene.model_dump()) == scene


@pytest.mark.parametrize("name", list(EDIT_RANGES))
def test_edit_counts(name):
    lo, hi = EDIT_RANGES[name]
    scene = builtin.get(name)
    assert len(scene.models) == 1
    assert lo <= scene.edit_count() <= hi


def test_all_primitives_and_operations_appear():
    types, ops = set(), set()
    for name in builtin.names():
        for model in builtin.get(name).models:
            types |= {e.type for e in model.edits}
            ops |= {e.op for e in model.edits}
    assert types == {c.model_fields["type"].default for c in PRIMITIVES}
    assert ops == set(OPERATIONS)


def test_default_scene_lighting_and_media():
    scene = builtin.get("default")
    assert any(isinstance(light, Sun) for light in scene.lights)
    assert any(isinstance(light, Spot) for light in scene.lights)
    assert isinstance(scene.environment, GradientSky)
    assert scene.fog is not None and 0 < scene.fog.sigma_s < 0.1 and 0 <= scene.fog.sigma_a < 0.1
    assert scene.camera.resolution == (640, 360)
    assert "head_1k" in {m.name for m in scene.models}


def test_instances_scene():
    scene = builtin.get("instances")
    assert len(scene.instances) >= 5
    assert len({inst.model for inst in scene.instances}) >= 2
    assert any(inst.motion is not None for inst in scene.instances)
    assert len({(inst.translation, inst.rotation, inst.scale) for inst in scene.instances}) == len(scene.instances)


def test_default_scene_round_trips_with_its_sidecar(tmp_path):
    scene = builtin.get("default")
    written = save(scene, tmp_path / "default.json")
    assert tmp_path / "head_1k.npz" in written
    assert load(tmp_path / "default.json") == scene


def test_tiny_field_has_a_surface_inside_its_bounds():
    from shared_scene.field import EditTable, evaluate_points

    model = builtin.get("tiny").models[0]
    table = EditTable.of(model.edits)
    lo, hi = model.bounds()
    axes = [np.linspace(a, b, 20) for a, b in zip(lo, hi, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    distance, albedo, roughness = evaluate_points(table, grid)
    assert np.all(np.isfinite(distance))
    assert (distance < 0).any() and (distance > 0).any()
    inside = distance < 0
    assert np.all((albedo[inside] >= 0) & (albedo[inside] <= 1))
    assert np.all((roughness[inside] >= 0) & (roughness[inside] <= 1))
    # Every point on the faces of the bounds lies outside the surface.
    face_points = []
    for axis in range(3):
        others = [a for a in range(3) if a != axis]
        u, v = np.meshgrid(axes[others[0]], axes[others[1]], indexing="ij")
        for value in (lo[axis], hi[axis]):
            p = np.empty((u.size, 3))
            p[:, others[0]], p[:, others[1]], p[:, axis] = u.ravel(), v.ravel(), value
            face_points.append(p)
    face_distance, _, _ = evaluate_points(table, np.concatenate(face_points))
    assert np.all(face_distance > 0)

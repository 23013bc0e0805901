"""The scene format: exact round trips, and bad input reported with file, field path and reason."""

from __future__ import annotations

import copy
import json
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shared_scene import SceneError, load, save, to_json
from shared_scene.packing import EditColumns
from shared_scene.primitives import PRIMITIVES, Ellipsoid
from shared_scene.scene import MAX_EDITS_PER_MODEL, Instance, Model, Scene

BASE = {
    "format": "claybench-scene",
    "version": 1,
    "models": [
        {
            "name": "blob",
            "resolution": 64,
            "edits": [
                {"type": "ellipsoid", "radii": [0.5, 0.4, 0.3], "blend": 0.05},
                {"type": "cuboid", "half_extents": [0.2, 0.2, 0.2], "translation": [0.4, 0, 0], "op": "subtract"},
                {"type": "torus", "major_radius": 0.3, "minor_radius": 0.05, "op": "paint", "albedo": [1, 0, 0]},
            ],
        }
    ],
    "instances": [{"model": "blob"}],
    "camera": {"fov_y": 35, "resolution": [320, 180]},
    "lights": [{"type": "sun"}, {"type": "spot", "position": [0, 2, 0], "direction": [0, -1, 0]}],
    "environment": {"type": "gradient_sky"},
    "fog": {"sigma_s": 0.01, "bounds": {"min": [-1, -1, -1], "max": [1, 1, 1]}},
}


def write(tmp_path, doc, name="scene.json"):
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return path


def load_error(path) -> SceneError:
    with pytest.raises(SceneError) as info:
        load(path)
    return info.value


def expect(tmp_path, mutate, field, words, sidecar_cols=None):
    """Mutate a copy of BASE, load it, and check the error names the file, the field path and the reason."""
    doc = copy.deepcopy(BASE)
    mutate(doc)
    path = write(tmp_path, doc)
    e = load_error(path)
    text = str(e)
    assert str(path) in text
    assert any(i.path == field for i in e.issues), f"no issue at {field!r}: {text}"
    assert words in text, text
    return e


# ------------------------------------------------------------------------------------------------ round trips

finite = st.floats(-10, 10, allow_nan=False, allow_infinity=False, width=64)
positive = st.floats(0.01, 5, width=64)
unit = st.floats(0, 1, width=64)


@st.composite
def edits(draw):
    cls = draw(st.sampled_from(PRIMITIVES))
    common = dict(
        op=draw(st.sampled_from(["add", "subtract", "paint"])),
        blend=draw(st.floats(0, 1, width=64)),
        translation=tuple(draw(finite) for _ in range(3)),
        rotation=tuple(draw(st.floats(0.1, 1, width=64)) for _ in range(4)),
        scale=draw(positive),
        albedo=tuple(draw(unit) for _ in range(3)),
        roughness=draw(unit),
    )
    return cls(**common)


@st.composite
def scenes(draw):
    models = []
    for i in range(draw(st.integers(1, 3))):
        body = [Ellipsoid(radii=tuple(draw(positive) for _ in range(3)))] + draw(st.lists(edits(), max_size=6))
        sidecar = f"m{i}.npz" if draw(st.booleans()) else None
        models.append(Model(name=f"m{i}", edits=tuple(body), edits_file=sidecar, resolution=draw(st.integers(8, 512))))
    instances = tuple(Instance(model=m.name, translation=tuple(draw(finite) for _ in range(3))) for m in models)
    return Scene(models=tuple(models), instances=instances)


@settings(max_examples=30, deadline=None)
@given(scenes())
def test_save_load_round_trip_is_exact(tmp_path_factory, scene):
    folder = tmp_path_factory.mktemp("rt")
    save(scene, folder / "s.json")
    again = load(folder / "s.json")
    assert again == scene
    assert to_json(again) == to_json(scene)


def test_loaded_file_saves_to_an_equal_scene(tmp_path):
    scene = load(write(tmp_path, BASE))
    save(scene, tmp_path / "copy.json")
    assert load(tmp_path / "copy.json") == scene


def test_sidecar_round_trip_keeps_float64_bits(tmp_path):
    e = Ellipsoid(radii=(0.1 + 1e-15, 1 / 3, np.pi), translation=(1e-300, -2.5e10, 7.0))
    scene = Scene(
        models=(Model(name="m", edits=(e,), edits_file="m.npz", voxel_size=0.01),), instances=(Instance(model="m"),)
    )
    save(scene, tmp_path / "s.json")
    assert "edits" not in json.loads((tmp_path / "s.json").read_text())["models"][0]
    assert load(tmp_path / "s.json").models[0].edits[0] == e


def test_save_refuses_to_overwrite_and_leaves_the_file_intact(tmp_path):
    target = write(tmp_path, "precious")
    with pytest.raises(Exception, match="already exists"):
        save(load(write(tmp_path, BASE, "other.json")), target)
    assert target.read_text() == "precious"


# ------------------------------------------------------------------------------------------------ bad input


def test_malformed_json_names_line_and_column(tmp_path):
    e = load_error(write(tmp_path, '{"models": [1, 2,, ]}'))
    assert "malformed JSON at line 1, column 18" in str(e)


def test_missing_file(tmp_path):
    assert "file not found" in str(load_error(tmp_path / "nope.json"))


def test_wrong_type(tmp_path):
    expect(tmp_path, lambda d: d["camera"].update(fov_y="wide"), "camera.fov_y", "must be a number")


@pytest.mark.parametrize("value", [float("nan"), float("inf"), float("-inf")])
def test_nan_and_inf_are_rejected(tmp_path, value):
    expect(
        tmp_path,
        lambda d: d["models"][0]["edits"][0]["radii"].__setitem__(1, value),
        "models[0].edits[0].radii[1]",
        "must be finite",
    )


def test_negative_size(tmp_path):
    expect(
        tmp_path,
        lambda d: d["models"][0]["edits"][2].update(minor_radius=-0.1),
        "models[0].edits[2].minor_radius",
        "must be > 0",
    )


def test_unknown_primitive(tmp_path):
    expect(
        tmp_path,
        lambda d: d["models"][0]["edits"][1].update(type="blob"),
        "models[0].edits[1]",
        "unknown primitive 'blob'",
    )


def test_unknown_operation(tmp_path):
    expect(
        tmp_path,
        lambda d: d["models"][0]["edits"][1].update(op="intersect"),
        "models[0].edits[1].op",
        "must be 'add', 'subtract' or 'paint'",
    )


def test_unknown_field_is_a_typo_not_ignored(tmp_path):
    expect(
        tmp_path, lambda d: d["models"][0]["edits"][0].update(radius=1.0), "models[0].edits[0].radius", "unknown field"
    )


def test_empty_model(tmp_path):
    expect(tmp_path, lambda d: d["models"][0].update(edits=[]), "models[0].edits", "no edits")


def test_model_without_add(tmp_path):
    expect(
        tmp_path, lambda d: d["models"][0].update(edits=d["models"][0]["edits"][1:]), "models[0].edits", "no 'add' edit"
    )


def test_instance_of_unknown_model(tmp_path):
    expect(tmp_path, lambda d: d["instances"].append({"model": "ghost"}), "instances[1].model", "unknown model 'ghost'")


def test_rounding_larger_than_box(tmp_path):
    expect(
        tmp_path,
        lambda d: d["models"][0]["edits"][1].update(rounding=0.5),
        "models[0].edits[1].rounding",
        "smallest half extent",
    )


def _sidecar(tmp_path, name="m.npz", n=2):
    EditColumns.from_edits([Ellipsoid()] * n).save_npz(tmp_path / name)


def test_missing_sidecar(tmp_path):
    expect(
        tmp_path,
        lambda d: (d["models"][0].pop("edits"), d["models"][0].update(edits_file="gone.npz")),
        "models[0].edits_file",
        "'gone.npz' not found",
    )


@pytest.mark.parametrize("rel, words", [("/tmp/m.npz", "not an absolute path"), ("../m.npz", "no '..'")])
def test_sidecar_must_stay_in_the_scene_folder(tmp_path, rel, words):
    expect(
        tmp_path,
        lambda d: (d["models"][0].pop("edits"), d["models"][0].update(edits_file=rel)),
        "models[0].edits_file",
        words,
    )


def test_sidecar_symlink_out_of_the_folder_is_refused(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    _sidecar(outside)
    inner = tmp_path / "scene"
    inner.mkdir()
    os.symlink(outside / "m.npz", inner / "m.npz")
    doc = copy.deepcopy(BASE)
    doc["models"][0].pop("edits")
    doc["models"][0]["edits_file"] = "m.npz"
    e = load_error(write(inner, doc))
    assert "must stay inside" in str(e)


def test_bad_edit_inside_a_sidecar_names_the_sidecar_and_the_row(tmp_path):
    cols = EditColumns.from_edits([Ellipsoid()] * 20)
    cols.params[12, 1] = -1.0
    cols.save_npz(tmp_path / "m.npz")
    e = expect(
        tmp_path,
        lambda d: (d["models"][0].pop("edits"), d["models"][0].update(edits_file="m.npz")),
        "models[0].edits[12].radii[1]",
        "must be > 0",
    )
    assert "sidecar m.npz" in str(e)


def test_sidecar_with_a_missing_column(tmp_path):
    np.savez(tmp_path / "m.npz", primitive=np.array(["ellipsoid"]))
    expect(
        tmp_path,
        lambda d: (d["models"][0].pop("edits"), d["models"][0].update(edits_file="m.npz")),
        "models[0].edits_file",
        "missing column op",
    )


@pytest.mark.parametrize(
    "rel, words",
    [
        ("/abs/sky.exr", "not an absolute path"),
        ("../sky.exr", "no '..'"),
        ("sky.exr", "'sky.exr' not found"),
        ("sky.png", "must name an .exr"),
    ],
)
def test_envmap_path(tmp_path, rel, words):
    expect(tmp_path, lambda d: d.update(environment={"type": "envmap", "path": rel}), "environment.path", words)


def test_too_many_edits_in_a_sidecar(tmp_path):
    _sidecar(tmp_path, n=MAX_EDITS_PER_MODEL + 1)  # refused from the column headers, before any data is read
    expect(
        tmp_path,
        lambda d: (d["models"][0].pop("edits"), d["models"][0].update(edits_file="m.npz")),
        "models[0].edits_file",
        f"at most {MAX_EDITS_PER_MODEL} per model",
    )


def test_resolution_past_its_limit(tmp_path):
    expect(tmp_path, lambda d: d["models"][0].update(resolution=4096), "models[0].resolution", "must be <= 2048")


def test_voxel_count_past_its_limit(tmp_path):
    # A 2 m cube at 1 mm voxels: 2000 per side is allowed, 8e9 voxels in all is not.
    def mutate(d):
        d["models"][0].pop("resolution")
        d["models"][0].update(voxel_size=0.001, edits=[{"type": "cuboid", "half_extents": [1, 1, 1]}])

    expect(tmp_path, mutate, "models[0].voxel_size", "at most 4294967296")


def test_voxels_per_side_past_its_limit(tmp_path):
    def mutate(d):
        d["models"][0].pop("resolution")
        d["models"][0].update(voxel_size=1e-4)

    expect(tmp_path, mutate, "models[0].voxel_size", "voxels along the longest side")


def test_image_resolution_past_its_limit(tmp_path):
    expect(tmp_path, lambda d: d["camera"].update(resolution=[100000, 10]), "camera.resolution[0]", "must be <= 8192")


def test_thin_lens_needs_its_parameters(tmp_path):
    expect(tmp_path, lambda d: d["camera"].update(type="thin_lens"), "camera.aperture_radius", "needs aperture_radius")


def test_several_problems_are_all_reported(tmp_path):
    doc = copy.deepcopy(BASE)
    doc["models"][0]["edits"][0]["radii"] = [1, -1, 1]
    doc["camera"] = {"fov_y": -5}
    e = load_error(write(tmp_path, doc))
    assert {i.path for i in e.issues} >= {"models[0].edits[0].radii[1]", "camera.fov_y"}

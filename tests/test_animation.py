"""Animation in the scene format: the keyframe math, camera paths, keyframed edits, scene snapshots at an instant,
their validation, and the built-in sequences."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

import shared_scene.bounds as bounds_module
from shared_scene import ClaybenchError, SceneError, builtin, load, save, to_json
from shared_scene.keyframes import catmull_rom_tangents, hermite, slerp, slerp_keys
from shared_scene.motion import instance_pose, matrix_quaternion
from shared_scene.packing import EditColumns
from shared_scene.primitives import rotation_matrix
from shared_scene.scene import Camera, Model, Scene
from shared_scene.timeline import MAX_KEYS

RNG = np.random.default_rng(7)

# ------------------------------------------------------------------------------------------------ keyframe math


def _random_keys(k: int, d: int = 3):
    times = np.cumsum(RNG.uniform(0.1, 1.0, k))
    return times, RNG.normal(size=(k, d))


def test_hermite_passes_through_its_keys_and_is_constant_outside_them():
    times, values = _random_keys(7)
    for monotone in (False, True):
        assert np.array_equal(hermite(times, values, times, monotone), values)
        assert np.array_equal(hermite(times, values, times[0] - 5.0, monotone), values[0])
        assert np.array_equal(hermite(times, values, times[-1] + 5.0, monotone), values[-1])
    assert np.array_equal(hermite([2.0], [[1.0, 2.0, 3.0]], [0.0, 9.0]), [[1.0, 2.0, 3.0]] * 2)


def test_hermite_is_c1_at_interior_keys():
    times, values = _random_keys(6)
    h = 1e-5

    def p(t):
        return hermite(times, values, t)

    for k in range(1, len(times) - 1):
        t = times[k]  # second-order one-sided differences, each side within its own cubic
        left = (3 * p(t) - 4 * p(t - h) + p(t - 2 * h)) / (2 * h)
        right = (-3 * p(t) + 4 * p(t + h) - p(t + 2 * h)) / (2 * h)
        np.testing.assert_allclose(left, right, atol=1e-6)
        np.testing.assert_allclose(right, catmull_rom_tangents(times, values)[k], atol=1e-6)


def test_hermite_reproduces_linear_motion_on_uniform_keys():
    times = np.arange(6) * 0.25
    start, velocity = np.array([1.0, -2.0, 0.5]), np.array([0.3, 4.0, -1.5])
    values = start + times[:, None] * velocity
    t = np.linspace(times[0], times[-1], 101)
    np.testing.assert_allclose(hermite(times, values, t), start + t[:, None] * velocity, rtol=0, atol=1e-12)


def test_fritsch_carlson_stays_within_the_keys_where_catmull_rom_overshoots():
    times = np.array([0.0, 1.0, 1.2, 3.0, 4.0])
    values = np.array([0.0, 0.0, 1.0, 1.0, 0.05])
    t = np.linspace(-0.5, 4.5, 2001)
    plain = hermite(times, values, t)
    assert plain.min() < -1e-3 and plain.max() > 1.0 + 1e-3  # the unlimited spline leaves [0, 1]
    limited = hermite(times, values, t, monotone=True)
    assert limited.min() >= 0.0 and limited.max() <= 1.0
    for k in range(len(times) - 1):  # monotone on every interval: within its two keys
        inside = (t >= times[k]) & (t <= times[k + 1])
        lo, hi = sorted(values[k : k + 2])
        assert np.all((limited[inside] >= lo) & (limited[inside] <= hi))
        assert np.all(np.diff(limited[inside]) * np.sign(values[k + 1] - values[k]) >= 0)


def test_fritsch_carlson_keeps_a_positive_scale_positive():
    times = np.array([0.0, 0.1, 0.2, 2.0])
    values = np.array([5.0, 1e-3, 4.0, 1e-3])
    t = np.linspace(0.0, 2.0, 4001)
    assert hermite(times, values, t).min() < 0  # Catmull-Rom would make the scale negative
    assert hermite(times, values, t, monotone=True).min() >= 1e-3


def _unit(q):
    q = np.asarray(q, dtype=np.float64)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _angle(a, b):
    return 2.0 * np.arccos(np.clip(np.abs(np.sum(_unit(a) * _unit(b), axis=-1)), 0.0, 1.0))


def test_slerp_endpoints_unit_norm_and_constant_angular_speed():
    q0, q1 = _unit(RNG.normal(size=4)), _unit(RNG.normal(size=4))
    s = np.linspace(0.0, 1.0, 33)
    q = slerp(q0, q1, s)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-15)
    assert _angle(q[0], q0) < 1e-7 and _angle(q[-1], q1) < 1e-7
    total = _angle(q0, q1)
    assert total <= np.pi  # the shortest arc
    np.testing.assert_allclose(_angle(q, q0), s * total, atol=1e-9)
    np.testing.assert_allclose(slerp(q0, -q1, s), q, atol=1e-15)  # q and -q are one rotation


def test_slerp_keys_pass_through_their_keys():
    times = np.array([0.0, 0.5, 2.0])
    keys = _unit(RNG.normal(size=(3, 4)))
    got = slerp_keys(times, keys, times)
    assert np.all(_angle(got, keys) < 1e-7)
    assert _angle(slerp_keys(times, keys, 9.0), keys[-1]) < 1e-7


@pytest.mark.parametrize(
    "q",
    [
        *_unit(np.random.default_rng(3).normal(size=(20, 4))),
        (1.0, 0.0, 0.0, 0.0),
        (0.0, 1.0, 0.0, 0.0),
        (0.0, 0.0, 1.0, 0.0),
        (0.0, 0.0, 0.0, 1.0),
        (1e-9, 0.0, 0.6, 0.8),
        (0.0, -0.6, 0.0, 0.8),
    ],
)
def test_matrix_quaternion_round_trips_through_rotation_matrix(q):
    r = rotation_matrix(q)
    back = matrix_quaternion(r)
    assert back[0] >= 0
    np.testing.assert_allclose(rotation_matrix(back), r, atol=1e-14)
    np.testing.assert_allclose(np.abs(np.dot(back, _unit(q))), 1.0, atol=1e-14)


# ------------------------------------------------------------------------------------------------ snapshots

BLOB = {
    "name": "blob",
    "resolution": 64,
    "edits": [
        {"type": "ellipsoid", "radii": [0.5, 0.4, 0.3], "blend": 0.05},
        {"type": "cuboid", "half_extents": [0.2, 0.2, 0.2], "translation": [0.4, 0, 0], "op": "subtract"},
        {"type": "torus", "major_radius": 0.3, "minor_radius": 0.05, "op": "paint", "albedo": [1, 0, 0]},
    ],
    "animation": [
        {
            "edit": 0,
            "keys": [
                {"time": 0.0, "translation": [0, 0, 0], "scale": 1.0},
                {"time": 0.5, "translation": [0, 0.2, 0], "scale": 1.3},
                {"time": 1.5, "translation": [0.1, 0.3, 0], "scale": 0.9},
            ],
        },
        {
            "edit": 1,
            "keys": [
                {"time": 0.0, "rotation": [1, 0, 0, 0], "blend": 0.0},
                {"time": 0.5, "rotation": [0.9238795325112867, 0, 0.3826834323650898, 0], "blend": 0.04},
                {"time": 1.5, "rotation": [0.8, 0.6, 0, 0], "blend": 0.01},
            ],
        },
    ],
}
DOC = {
    "format": "claybench-scene",
    "version": 1,
    "models": [BLOB, {"name": "still", "resolution": 32, "edits": [{"type": "ellipsoid"}]}],
    "instances": [
        {"model": "blob"},
        {"model": "still", "translation": [1, 0, 0], "motion": {"linear": [0.5, 0, 0], "angular": [0, 2, 0.5]}},
        {"model": "still", "translation": [-1, 0, 0]},
    ],
    "camera": {
        "fov_y": 35,
        "resolution": [160, 90],
        "path": {
            "keys": [
                {"time": 0.0, "position": [0, 1, 4], "target": [0, 0.5, 0]},
                {"time": 1.0, "position": [2, 1, 3], "target": [0, 0.5, 0], "fov_y": 50},
                {"time": 2.0, "position": [4, 1, 0], "target": [0, 0.4, 0]},
            ]
        },
    },
}


def write(tmp_path, doc, name="scene.json"):
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


@pytest.fixture
def scene(tmp_path) -> Scene:
    return load(write(tmp_path, DOC))


def test_model_at_a_key_time_is_the_model_built_by_hand_from_the_key_values(scene):
    blob = scene.model("blob")
    for i, t in enumerate((0.0, 0.5, 1.5)):
        snapshot = blob.at(t)
        edits = list(blob.edits)
        for track in BLOB["animation"]:
            values = {n: v for n, v in track["keys"][i].items() if n != "time"}
            edits[track["edit"]] = type(edits[track["edit"]]).model_validate({**dict(edits[track["edit"]]), **values})
        by_hand = Model(name="blob", edits=tuple(edits), voxel_size=blob.voxel_pitch())
        turned = snapshot.edits[1]
        np.testing.assert_allclose(turned.rotation, by_hand.edits[1].rotation, rtol=0, atol=1e-15)  # normalised
        unturned = turned.model_copy(update={"rotation": by_hand.edits[1].rotation})
        assert snapshot.model_copy(update={"edits": (snapshot.edits[0], unturned, snapshot.edits[2])}) == by_hand
        assert not snapshot.animated and snapshot.resolution is None
        assert snapshot.edits[2] is blob.edits[2]


def test_model_at_keeps_the_voxel_pitch_and_the_unanimated_model(scene):
    blob, still = scene.model("blob"), scene.model("still")
    for t in np.linspace(-1.0, 3.0, 9):
        snapshot = blob.at(t)
        assert snapshot.voxel_pitch() == blob.voxel_pitch()
        assert snapshot.edits_file == blob.edits_file
    assert blob.at(0.5).sampled_resolution() != blob.resolution  # the extent changed, the pitch did not
    assert still.at(0.7) is still


def test_model_at_rebuilds_the_boxes_of_the_animated_edits_only(scene, monkeypatch):
    blob = scene.model("blob")
    blob.bounds()
    sizes = []
    real = bounds_module.world_bounds

    def spy(edits):
        sizes.append(len(edits))
        return real(edits)

    monkeypatch.setattr(bounds_module, "world_bounds", spy)
    snapshot = blob.at(0.25)
    assert sizes == [1]  # the one animated add; the other edits keep their boxes
    lo, hi = snapshot.bounds()
    fresh = Model(name="x", edits=tuple(e.model_copy() for e in snapshot.edits), voxel_size=snapshot.voxel_size)
    np.testing.assert_array_equal(lo, fresh.bounds()[0])
    np.testing.assert_array_equal(hi, fresh.bounds()[1])


def test_surface_margins_sort_only_the_nearest_adds_and_agree_with_a_full_sort(monkeypatch):
    def full_sort(q, blend):
        key = q - bounds_module.SMIN_REACH * blend
        order = np.argsort(key, kind="stable")
        partial = np.concatenate([[0.0], np.cumsum(bounds_module.SMIN_DROP * blend[order])])
        closed = np.flatnonzero(key[order] > partial[:-1])
        count = int(closed[0]) if len(closed) else len(key)
        near = order[:count]
        return bool(np.all(q[near] > partial[count] + bounds_module.SMIN_DROP * blend[near]))

    adds = [e for e in builtin.get("head_1k").models[0].edits if e.op == "add"]
    bounds = bounds_module.world_bounds(adds)
    fast = bounds_module.surface_margins(adds, *bounds)
    monkeypatch.setattr(bounds_module, "_clear_of_the_surface", full_sort)
    np.testing.assert_array_equal(fast, bounds_module.surface_margins(adds, *bounds))


def test_camera_at_follows_its_path(scene):
    keys = DOC["camera"]["path"]["keys"]
    for key in keys:
        camera = scene.camera.at(key["time"])
        assert camera.path is None
        assert camera.position == tuple(map(float, key["position"]))
        assert camera.target == tuple(map(float, key["target"]))
        assert camera.fov_y == key.get("fov_y", DOC["camera"]["fov_y"])
    assert scene.camera.at(-3.0).position == (0.0, 1.0, 4.0)
    fovs = [scene.camera.at(t).fov_y for t in np.linspace(0.0, 2.0, 41)]
    assert min(fovs) >= 35.0 and max(fovs) <= 50.0
    still = Camera()
    assert still.at(1.0) is still


def test_scene_at_poses_instances_like_instance_pose(scene):
    points = RNG.normal(size=(50, 3))
    for t in (0.0, 0.37, 2.5):
        snapshot = scene.at(t)
        assert not snapshot.animated
        for inst, posed in zip(scene.instances, snapshot.instances, strict=True):
            assert posed.motion is None
            expected = instance_pose(inst, t).apply(points)
            np.testing.assert_allclose(instance_pose(posed, 0.0).apply(points), expected, rtol=0, atol=1e-12)
        assert snapshot.instances[0] is scene.instances[0] and snapshot.instances[2] is scene.instances[2]
        assert snapshot.models[1] is scene.models[1]
        assert snapshot.camera == scene.camera.at(t)
        assert snapshot.models[0] == scene.models[0].at(t)


def test_static_scenes_are_their_own_snapshot_and_serialise_without_the_new_fields():
    tiny = builtin.get("tiny")
    assert not tiny.animated and tiny.at(3.0) is tiny
    doc = json.loads(to_json(tiny))
    assert "path" not in doc["camera"] and all("animation" not in m for m in doc["models"])
    assert builtin.get("instances").animated


def test_animated_scene_round_trips_and_its_sidecar_holds_the_edits_alone(scene, tmp_path):
    sidecar = scene.model_copy(
        update={"models": (scene.models[0].model_copy(update={"edits_file": "blob.npz"}), scene.models[1])}
    )
    save(sidecar, tmp_path / "out" / "s.json")
    again = load(tmp_path / "out" / "s.json")
    assert again == sidecar and again.animated
    doc = json.loads((tmp_path / "out" / "s.json").read_text())
    assert "edits" not in doc["models"][0] and len(doc["models"][0]["animation"]) == 2
    assert "fov_y" not in doc["camera"]["path"]["keys"][0]
    assert "blend" not in doc["models"][0]["animation"][0]["keys"][0]
    stored = EditColumns.load_npz(tmp_path / "out" / "blob.npz", 10)
    assert stored.records() == EditColumns.from_edits(scene.models[0].edits).records()


# ------------------------------------------------------------------------------------------------ bad input


def expect(tmp_path, mutate, field, words):
    """Mutate a copy of DOC, load it, and check the error names the file, the field path and the reason."""
    doc = copy.deepcopy(DOC)
    mutate(doc)
    path = write(tmp_path, doc)
    with pytest.raises(SceneError) as info:
        load(path)
    text = str(info.value)
    assert str(path) in text
    assert any(i.path == field for i in info.value.issues), f"no issue at {field!r}: {text}"
    assert words in text, text


def _track(doc, i=0):
    return doc["models"][0]["animation"][i]


def _path_keys(doc):
    return doc["camera"]["path"]["keys"]


@pytest.mark.parametrize(
    "mutate, field, words",
    [
        (lambda d: _track(d, 1).update(edit=3), "models[0].animation[1].edit", "no edit 3: the model has 3 edits"),
        (lambda d: _track(d, 1).update(edit=-1), "models[0].animation[1].edit", "must be >= 0"),
        (lambda d: _track(d, 1).update(edit=0), "models[0].animation[1].edit", "edit 0 already has a track"),
        (lambda d: _track(d)["keys"][2].update(time=0.5), "models[0].animation[0].keys[2].time", "strictly"),
        (lambda d: _path_keys(d)[1].update(time=-1.0), "camera.path.keys[1].time", "strictly"),
        (lambda d: _track(d).update(keys=[]), "models[0].animation[0].keys", "at least one key"),
        (lambda d: d["camera"]["path"].update(keys=[]), "camera.path.keys", "at least one key"),
        (
            lambda d: _track(d)["keys"][1].pop("scale"),
            "models[0].animation[0].keys[1]",
            "keys translation, but keys[0] keys translation, scale",
        ),
        (lambda d: _track(d)["keys"][0].update(scale=-1.0), "models[0].animation[0].keys[0].scale", "must be > 0"),
        (
            lambda d: _track(d).update(keys=[{"time": 0.0}]),
            "models[0].animation[0].keys[0]",
            "names none of translation, rotation, scale, blend",
        ),
        (lambda d: _track(d)["keys"][0].update(colour=1), "models[0].animation[0].keys[0].colour", "unknown field"),
        (
            lambda d: _path_keys(d)[1].update(position=[0, 0.5, 0]),
            "camera.path.keys[1]",
            "target: must differ from position",
        ),
        (
            lambda d: _path_keys(d)[2].update(position=[0, 3, 0]),
            "camera.path.keys[2]",
            "up: must not be parallel to the viewing direction",
        ),
        (lambda d: _path_keys(d)[0].update(fov_y=180), "camera.path.keys[0].fov_y", "must be < 180"),
    ],
)
def test_bad_animation_is_named_with_its_field_path(tmp_path, mutate, field, words):
    expect(tmp_path, mutate, field, words)


def test_too_many_keys_are_refused(tmp_path):
    def many(d):
        _path_keys(d)[:] = [{"time": float(i), "position": [0, 1, 4], "target": [0, 0, 0]} for i in range(MAX_KEYS + 1)]

    expect(tmp_path, many, "camera.path.keys", f"at most {MAX_KEYS} items")

    def many_edit_keys(d):
        _track(d)["keys"] = [{"time": float(i), "scale": 1.0} for i in range(MAX_KEYS + 1)]

    expect(tmp_path, many_edit_keys, "models[0].animation[0].keys", f"at most {MAX_KEYS} items")


def test_a_degenerate_camera_instant_names_the_path_and_the_time(tmp_path):
    doc = copy.deepcopy(DOC)
    doc["camera"]["path"]["keys"] = [
        {"time": 0.0, "position": [0, 0, 1], "target": [0, 0, 0]},
        {"time": 1.0, "position": [0, 0, -1], "target": [0, 0, 0]},
    ]
    scene = load(write(tmp_path, doc))  # every key is a valid view; the instant between them is not
    scene.at(0.25)
    with pytest.raises(ClaybenchError, match=r"camera\.path: at t = 0\.5 s: target: must differ from position"):
        scene.at(0.5)


def test_a_snapshot_past_a_model_limit_names_the_model_and_the_time(tmp_path):
    doc = copy.deepcopy(DOC)
    _track(doc)["keys"][2]["scale"] = 60.0  # 60× the size at the same voxel pitch: past 2048 voxels a side
    scene = load(write(tmp_path, doc))
    scene.at(0.5)
    with pytest.raises(ClaybenchError, match=r"model 'blob' at t = 1\.5 s: voxel_size: .* at most 2048"):
        scene.at(1.5)


# ------------------------------------------------------------------------------------------------ built-ins

SEQUENCES = ["seq_static", "seq_orbit", "seq_disocclusion", "seq_lion_mouth"]


def test_sequences_are_registered_small_and_animated_as_stated():
    for name in SEQUENCES:
        assert name in builtin.names()
        assert all(m.resolution <= 96 for m in builtin.get(name).models)
    assert not builtin.get("seq_static").animated
    orbit = builtin.get("seq_orbit")
    assert orbit.camera.path is not None and len(orbit.camera.path.keys) >= 5
    assert orbit.camera.path.keys[-1].time == pytest.approx(2.0)
    moving = [i for i in builtin.get("seq_disocclusion").instances if i.motion is not None]
    assert len(moving) == 2 and builtin.get("seq_disocclusion").camera.path is None


def test_the_lion_opens_its_mouth_with_the_voxel_pitch_kept():
    scene = builtin.get("seq_lion_mouth")
    head = scene.models[0]
    assert head.animated and len(head.edits) == 1_000
    jaw = next(i for i, e in enumerate(head.edits) if e.translation == builtin.lion.LOWER_JAW_CENTRE)
    assert jaw in {track.edit for track in head.animation}
    closed, half, opened = (head.at(t) for t in (0.0, 0.5, 1.0))
    assert closed.edits[jaw] == head.edits[jaw]
    assert opened.edits[jaw].translation[1] < half.edits[jaw].translation[1] < head.edits[jaw].translation[1]
    assert closed.voxel_pitch() == opened.voxel_pitch() == head.voxel_pitch()


def test_the_rock_uncovers_the_critter_within_a_second():
    from shared_scene.trace import sphere_trace

    scene = builtin.get("seq_disocclusion")
    scene = scene.model_copy(update={"camera": scene.camera.model_copy(update={"resolution": (80, 45)})})
    critter = [i for i, inst in enumerate(scene.instances) if inst.model == "critter"]
    seen = [np.isin(sphere_trace(scene.at(t)).instance, critter).sum() for t in (0.0, 1.0)]
    assert seen[0] == 0 and seen[1] > 20

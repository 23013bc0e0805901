"""Damaged inputs of every class exit with code 2 and one sentence naming the file, without a traceback, within
bounded memory; a fuzzer over scene documents finds nothing that is neither valid nor a named error."""

from __future__ import annotations

import copy
import json
import os
import struct
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from realtime.frames import FRAME_META_KEYS
from shared_scene import ClaybenchError, builtin, load, save
from shared_scene.scene import Scene

ROOT = Path(__file__).resolve().parents[1]
# Runs the CLI in a fresh process and reports its peak resident memory (KiB) on the last line of stderr: VmHWM,
# the high-water mark of this address space (getrusage's ru_maxrss would carry over the parent's across exec).
RUN = """
import re, sys
from claybench.cli import app
code = 0
try:
    app(sys.argv[1:], prog_name="claybench")
except SystemExit as exc:
    code = exc.code if isinstance(exc.code, int) else 1
peak = re.search(r"VmHWM:\\s+(\\d+)", open("/proc/self/status").read()).group(1)
print(f"PEAK {peak}", file=sys.stderr)
sys.exit(code)
"""


# Root passes every permission check through CAP_DAC_OVERRIDE; without it (and CAP_DAC_READ_SEARCH) in its
# bounding set, a process run as root meets the file modes as any user does.
AS_A_USER = ["setpriv", "--bounding-set", "-dac_override,-dac_read_search"] if os.geteuid() == 0 else []


def claybench(*args, prefix=()) -> tuple[int, str, int]:
    """(exit code, stderr without the PEAK line, peak memory in MiB) of ``claybench ARGS`` in a fresh process, run
    through ``prefix`` (a command that starts it)."""
    run = subprocess.run(
        [*prefix, sys.executable, "-c", RUN, *map(str, args)], capture_output=True, text=True, cwd=ROOT, timeout=600
    )
    lines = run.stderr.rstrip().splitlines()
    peak = int(lines[-1].split()[1]) // 1024 if lines and lines[-1].startswith("PEAK") else -1
    return run.returncode, "\n".join(lines[:-1]), peak


@pytest.fixture(scope="module")
def baseline_mib() -> int:
    code, _, peak = claybench("validate", "tiny")
    assert code == 0
    return peak


@pytest.fixture(scope="module")
def head(tmp_path_factory) -> Path:
    """head_1k exported: a scene file with an .npz sidecar."""
    folder = tmp_path_factory.mktemp("head")
    save(builtin.get("head_1k"), folder / "scene.json")
    return folder


def refused(args, named: str, baseline: int, extra_mib: int = 150, prefix=()):
    code, err, peak = claybench(*args, prefix=prefix)
    assert code == 2, err
    assert "Traceback" not in err and named in err, err
    first, *more = err.strip().splitlines()  # one sentence a line: the error, then any further issue of its file
    assert first.startswith("error: ") and all(line.startswith(first[7:].split(": ")[0] + ": ") for line in more), err
    assert peak < baseline + extra_mib, f"peak {peak} MiB against {baseline} MiB for a valid file"
    return err


def test_a_truncated_sidecar_is_named(head, tmp_path, baseline_mib):
    data = (head / "head_1k.npz").read_bytes()
    folder = tmp_path / "cut"
    folder.mkdir()
    (folder / "scene.json").write_text((head / "scene.json").read_text())
    (folder / "head_1k.npz").write_bytes(data[: len(data) // 2])
    refused(("validate", folder / "scene.json"), "head_1k.npz", baseline_mib)
    (folder / "head_1k.npz").write_bytes(os.urandom(4096))
    refused(("validate", folder / "scene.json"), "head_1k.npz", baseline_mib)


def test_a_corrupt_deflate_stream_is_named(head, tmp_path, baseline_mib):
    """A sidecar whose first compressed block is of the reserved type (it raised zlib's 'Error -3 while
    decompressing data', an internal error)."""
    data = bytearray((head / "head_1k.npz").read_bytes())
    start = data.index(b"PK\x03\x04")
    name_length, extra_length = struct.unpack_from("<HH", data, start + 26)
    data[start + 30 + name_length + extra_length] = 0xFF  # BFINAL 1, BTYPE 11: no such block
    folder = tmp_path / "corrupt"
    folder.mkdir()
    (folder / "scene.json").write_text((head / "scene.json").read_text())
    (folder / "head_1k.npz").write_bytes(bytes(data))
    err = refused(("validate", folder / "scene.json"), "head_1k.npz", baseline_mib)
    assert "edits_file" in err


def test_a_compression_bomb_is_refused_from_its_headers(head, tmp_path, baseline_mib):
    """A member that declares 400 MB of zeros behind a 1,000-row header: refused before inflating it."""
    bomb = tmp_path / "bomb"
    bomb.mkdir()
    (bomb / "scene.json").write_text((head / "scene.json").read_text())
    with zipfile.ZipFile(head / "head_1k.npz") as src, zipfile.ZipFile(bomb / "head_1k.npz", "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "params.npy":
                data += bytes(400 * 2**20)
            dst.writestr(info.filename, data, compress_type=zipfile.ZIP_DEFLATED)
    assert (bomb / "head_1k.npz").stat().st_size < 5 * 2**20
    err = refused(("validate", bomb / "scene.json"), "head_1k.npz", baseline_mib)
    assert "declares" in err
    refusal, headers, inflating = _bomb_times(bomb / "head_1k.npz")
    assert refusal < 10 * headers and refusal < inflating / 20, (refusal, headers, inflating)


def _bomb_times(path: Path) -> tuple[float, float, float]:
    """Seconds of the sidecar reader refusing the bomb and of reading its zip directory and each member's first 128
    bytes (the .npy headers), the least of 5 each, and of inflating its large member once: the refusal costs what
    the headers do, not what inflating would."""
    import time

    from shared_scene.packing import EditColumns

    def least(fn, repeats: int = 5) -> float:
        best = float("inf")
        for _ in range(repeats):
            start = time.perf_counter()
            fn()
            best = min(best, time.perf_counter() - start)
        return best

    def refuse():
        with pytest.raises(ValueError, match="declares"):
            EditColumns.load_npz(path, 100_000)

    def headers():
        with zipfile.ZipFile(path) as z:
            for info in z.infolist():
                with z.open(info) as member:
                    member.read(128)

    def inflate():
        with zipfile.ZipFile(path) as z:
            z.read("params.npy")

    return least(refuse), least(headers), least(inflate, 1)


@pytest.mark.parametrize(
    "text, says",
    [
        ('{"format": "claybench-scene", "format": "claybench-scene"}', "duplicate key 'format'"),
        ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
        ('{"version": ' + "9" * 5000 + "}", "version: must be 1"),
        ('{"models": [}', "malformed JSON"),
    ],
)
def test_malformed_scene_documents_are_named(tmp_path, baseline_mib, text, says):
    path = tmp_path / "scene.json"
    path.write_text(text)
    err = refused(("validate", path), str(path), baseline_mib)
    assert says in err


def test_values_that_overflow_when_normalised_are_refused(tmp_path):
    doc = json.loads(save_text(builtin.get("tiny")))
    doc["lights"][0]["direction"] = [1e200, 0.0, 0.0]
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ClaybenchError, match=r"lights\[0\]\.direction"):
        load(path)
    doc["lights"][0]["direction"] = [0.0, -1.0, 0.0]
    doc["camera"]["target"], doc["camera"]["position"] = [1e308, 0, 0], [-1e308, 0, 0]
    path.write_text(json.dumps(doc))
    with pytest.raises(ClaybenchError, match=r"camera.*target"):
        load(path)


def test_outputs_that_cannot_be_written_are_refused_before_any_work(tmp_path, baseline_mib):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    refused(("frame", "tiny", "--out", blocker / "frame"), str(blocker), baseline_mib, extra_mib=400)
    assert blocker.read_text() == "not a folder"
    from shared_scene.files import check_targets

    with pytest.raises(ClaybenchError, match="NUL"):
        check_targets([tmp_path / "x\0y" / "frame.json"], overwrite=False)


def test_a_read_only_output_folder_is_refused_before_any_work(tmp_path, baseline_mib):
    """Run as root (as here), the command runs without the capability that overrides file modes (:data:`AS_A_USER`),
    so the folder's mode is what refuses it; the same command with the capability writes there."""
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        args = ("frame", "tiny", "--scale", 0.1, "--out", locked / "frame")
        refused(args, "not writable", baseline_mib, extra_mib=400, prefix=AS_A_USER)
        assert not any(locked.iterdir())
        if AS_A_USER:
            code, err, _ = claybench(*args)
            assert code == 0, err  # root with its capability: the refusal above came from the mode alone
    finally:
        locked.chmod(0o755)


def test_oversized_requests_are_refused(tmp_path, baseline_mib, monkeypatch):
    monkeypatch.setenv("CLAYBENCH_CACHE", str(tmp_path / "cache"))  # no cached mesh of tiny: the mesher must run
    refused(("eval", "tiny", "--resolution", 100_000), "resolution 100000", baseline_mib, extra_mib=400)
    memory = ("--memory-limit", 0.001)  # about 1 MiB: less than the measured bytes per block need
    refused(("frame", "tiny", *memory, "--out", tmp_path / "m"), "point clouds", baseline_mib, extra_mib=400)
    refused(("gt", "tiny", *memory, "--out", tmp_path / "m"), "meshing model 'tiny'", baseline_mib, extra_mib=400)
    assert not (tmp_path / "m").exists()
    big = builtin.get("tiny")
    big = big.model_copy(update={"camera": big.camera.model_copy(update={"resolution": (8000, 4500)})})
    save(big, tmp_path / "big.json")
    refused(("frame", tmp_path / "big.json", "--scale", 2, "--out", tmp_path / "f"), "8192", baseline_mib, 400)
    assert not (tmp_path / "f").exists()


def test_memory_per_pixel_is_refused_before_allocating(tmp_path, baseline_mib):
    """``frame`` on the largest camera the format allows (8192²: it grew past 7.5 GB before anything refused it) is
    refused with its estimate before any pixel is allocated, the peak staying near a valid run's; ``sequence`` and
    ``tune`` count their runs, frames and problem."""
    from realtime.memory import frame_bytes, sequence_bytes

    huge = builtin.get("tiny")
    huge = huge.model_copy(update={"camera": huge.camera.model_copy(update={"resolution": (8192, 8192)})})
    save(huge, tmp_path / "huge.json")
    estimate = frame_bytes(8192 * 8192) / 2**30
    limit = ("--memory-limit", round(estimate / 2, 1))  # this machine's memory may exceed the estimate: ask for less
    err = refused(("frame", tmp_path / "huge.json", *limit, "--out", tmp_path / "f"), "8192x8192", baseline_mib, 400)
    assert f"needs about {estimate:.1f} GiB" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "f").exists()
    w, h = (round(0.25 * n) for n in builtin.get("seq_static").camera.resolution)
    per_run = sequence_bytes(w * h, 16, 4) - sequence_bytes(w * h, 16, 3)
    assert per_run > w * h * 300  # the runs are counted
    small = ("--memory-limit", 0.01)
    args = ("sequence", "seq_static", "--frames", 16, "--runs", 4, "--scale", 0.25, *small, "--out", tmp_path / "s")
    assert "the sequence of 16 frames x 4 runs" in refused(args, "needs about", baseline_mib, 400)
    args = ("tune", "default", "--budget-ms", 10, *small, "--out", tmp_path / "t")
    assert "the tune's trials" in refused(args, "needs about", baseline_mib, 400)
    assert not (tmp_path / "s").exists() and not (tmp_path / "t").exists()


def test_a_damaged_gbuffer_is_named(tmp_path, baseline_mib):
    code, err, _ = claybench("frame", "tiny", "--scale", 0.1, "--out", tmp_path / "rt")
    assert code == 0, err
    exr = tmp_path / "rt" / "gbuffer_0.exr"
    exr.write_bytes(exr.read_bytes()[:200])
    refused(("compare", tmp_path / "rt", tmp_path / "gt", "--out", tmp_path / "c"), "gbuffer_0.exr", baseline_mib, 400)


def test_a_frame_folder_that_disagrees_with_its_frame_json_is_named(tmp_path, baseline_mib):
    """compare of a frame.json missing a key (it raised KeyError) or of a gbuffer of another size than frame.json
    says (a NumPy broadcast error): a named error, exit 2."""
    code, err, _ = claybench("frame", "tiny", "--scale", 0.1, "--out", tmp_path / "rt")
    assert code == 0, err
    meta_path = tmp_path / "rt" / "frame.json"
    meta = json.loads(meta_path.read_text())
    assert set(meta) == {"format", "version", "timing_ms", *FRAME_META_KEYS}  # the keys read_frames requires
    args = ("compare", tmp_path / "rt", tmp_path / "gt", "--out", tmp_path / "c")
    meta_path.write_text(json.dumps({k: v for k, v in meta.items() if k != "instance_voxel"}))
    assert "frame.json: instance_voxel: missing" in refused(args, "frame.json", baseline_mib, 400)
    w, h = meta["resolution"]
    meta_path.write_text(json.dumps({**meta, "resolution": [w + 1, h]}))
    err = refused(args, "gbuffer_0.exr", baseline_mib, 400)
    assert f"{w}x{h} pixels, but" in err and f"says resolution {w + 1}x{h}" in err


def test_a_reference_folder_that_is_not_what_was_written_is_named(tmp_path):
    from offline.io import read_reference

    (tmp_path / "reference.json").write_text('{"format": "claybench-reference", "version": 1, "exr_sha256": "0"}')
    (tmp_path / "reference.exr").write_bytes(b"\x76\x2f\x31\x01garbage")
    with pytest.raises(ClaybenchError, match="reference.exr.*SHA-256"):
        read_reference(tmp_path)


def save_text(scene: Scene) -> str:
    from shared_scene.io import to_json

    return to_json(scene)


VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e308, -1e308, 5e-324, 1e-200, 0.0, -0.0]),
    st.text(max_size=8),
    st.lists(st.floats(-1e300, 1e300), max_size=5),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)


def test_a_sidecar_path_holding_a_nul_is_named(tmp_path, baseline_mib):
    """It raised 'embedded null byte' from the file system, an internal error."""
    doc = json.loads(save_text(builtin.get("tiny")))
    del doc["models"][0]["edits"]
    doc["models"][0]["edits_file"] = "edits\u0000.npz"
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(doc))
    err = refused(("validate", path), str(path), baseline_mib)
    assert "models[0].edits_file: must not hold a NUL character" in err


def test_an_integer_beyond_the_digit_limit_and_a_sidecar_name_too_long_name_their_fields(tmp_path, baseline_mib):
    """They named the file alone: Python's digit limit stopped the JSON reader before any field was known, and the
    file system refused the name ('File name too long') outside the field's check."""
    doc = json.loads(save_text(builtin.get("tiny")))
    text = json.dumps(doc).replace(f'"resolution": {doc["models"][0]["resolution"]}', '"resolution": ' + "9" * 5000)
    path = tmp_path / "scene.json"
    path.write_text(text)
    assert "models[0].resolution: must be an integer" in refused(("validate", path), str(path), baseline_mib)
    del doc["models"][0]["edits"]
    doc["models"][0]["edits_file"] = "x" * 5000 + ".npz"
    path.write_text(json.dumps(doc))
    assert "models[0].edits_file: cannot be looked up" in refused(("validate", path), str(path), baseline_mib)


def huge_blend() -> dict:
    """The tiny scene with a blend whose box overflows float64 (found by fuzzing: it raised OverflowError)."""
    doc = json.loads(save_text(builtin.get("tiny")))
    doc["models"][0]["edits"][0]["blend"] = 1e308
    return doc


def test_a_blend_whose_box_overflows_is_named(tmp_path):
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(huge_blend()))
    with pytest.raises(ClaybenchError, match=r"models\[0\]\.edits: the box that holds the surface overflows"):
        load(path)


def _paths(doc, prefix=()):
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _paths(v, (*prefix, i))


def _parent(doc, path):
    for key in path[:-1]:
        doc = doc[key]
    return doc


@st.composite
def mutated_documents(draw):
    doc = json.loads(save_text(builtin.get(draw(st.sampled_from(["tiny", "instances"])))))
    for _ in range(draw(st.integers(1, 4))):
        paths = [p for p in _paths(doc) if p]
        path = draw(st.sampled_from(paths))
        parent, key = _parent(doc, path), path[-1]
        action = draw(st.sampled_from(["replace", "delete", "duplicate"]))
        if action == "replace":
            parent[key] = draw(VALUES)
        elif action == "delete":
            del parent[key]
        elif isinstance(parent, list):
            parent.append(copy.deepcopy(parent[key]))
        else:
            parent[f"{key}_copy" if draw(st.booleans()) else key] = copy.deepcopy(parent[key])
    return doc


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(mutated_documents())
@example(doc=huge_blend())
def test_every_mutated_scene_is_valid_or_a_named_error(tmp_path, doc):
    path = tmp_path / "fuzz.json"
    path.write_text(json.dumps(doc))
    try:
        scene = load(path)
    except ClaybenchError as exc:
        assert str(path) in str(exc)
        return
    assert isinstance(scene, Scene)


def test_a_damaged_environment_map_is_named_at_its_field(tmp_path, baseline_mib):
    """A truncated or 4-byte environment map passed ``validate`` and failed inside Mitsuba; now every command that
    loads the scene names ``environment.path`` in one sentence (the OpenEXR library's own warnings kept off the
    terminal)."""
    from shared_scene.imageio import write_exr
    from shared_scene.lights import EnvironmentMap

    scene = builtin.get("tiny").model_copy(update={"environment": EnvironmentMap(path="sky.exr")})
    path = tmp_path / "scene.json"
    save(scene, path)
    sky = np.random.default_rng(0).random((32, 64, 3)).astype(np.float32)
    write_exr(tmp_path / "sky.exr", {c: sky[..., i] for i, c in enumerate("RGB")})
    code, err, _ = claybench("validate", path)
    assert code == 0, err
    data = (tmp_path / "sky.exr").read_bytes()
    for damaged in (data[: len(data) // 2], data[:4]):
        (tmp_path / "sky.exr").write_bytes(damaged)
        err = refused(("validate", path), "environment.path", baseline_mib)
        assert str(path) in err and "not a readable OpenEXR file" in err and len(err.strip().splitlines()) == 1
    write_exr(tmp_path / "sky.exr", {"Y": sky[..., 0]})
    assert "has no R, G, B channel" in refused(("validate", path), "environment.path", baseline_mib)

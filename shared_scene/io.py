"""``load`` and ``save`` of scene files; ``load(save(scene))`` equals ``scene`` exactly.

A model's edits live inline or in a ``.npz`` sidecar (``edits_file``, relative to the scene's folder). Both
paths, an environment map's path and a loose model's texture must stay inside the scene's folder. Writes go to a
temporary name and are renamed into place; an existing file is replaced only with ``overwrite=True``.
"""

from __future__ import annotations

import functools
import json
import os
import zipfile
import zlib
from pathlib import Path

from pydantic import TypeAdapter, ValidationError

from .errors import ClaybenchError, Issue, SceneError, from_validation_error
from .files import atomic_write, check_targets, parse_json
from .imageio import exr_size, read_exr
from .packing import EditColumns
from .primitives import Edit, relative_path
from .scene import MAX_EDITS_PER_MODEL, Scene
from .splat_brush import texture_issues

_EDITS = TypeAdapter(tuple[Edit, ...])
MAX_SCENE_BYTES = 256 * 2**20  # a scene file larger than this is refused unread (edits belong in sidecars)


def _inside(folder: Path, relative: str) -> Path | None:
    """The resolved path of ``relative`` under ``folder``, or None when it escapes (via '..' or a symlink)."""
    target = (folder / relative).resolve()
    return target if target.is_relative_to(folder.resolve()) else None


def _read_sidecar(file: str, folder: Path, where: str, rel: str) -> list[dict]:
    try:
        path = _inside(folder, rel)
        found = path is not None and path.is_file()
    except OSError as exc:  # a name the file system refuses (too long, a component not a folder …)
        raise SceneError(file, [Issue(f"{where}.edits_file", f"cannot be looked up: {exc.strerror}")]) from None
    if path is None:
        raise SceneError(file, [Issue(f"{where}.edits_file", "must stay inside the scene file's folder")])
    if not found:
        raise SceneError(file, [Issue(f"{where}.edits_file", f"sidecar {rel!r} not found")])
    try:
        cols = EditColumns.load_npz(path, MAX_EDITS_PER_MODEL)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise SceneError(file, [Issue(f"{where}.edits_file", f"sidecar {rel!r} unreadable: {exc}")]) from None
    if len(cols) > MAX_EDITS_PER_MODEL:
        raise SceneError(
            file, [Issue(f"{where}.edits", f"{len(cols)} edits in {rel!r}: at most {MAX_EDITS_PER_MODEL} per model")]
        )
    try:
        return list(_EDITS.validate_python(cols.records()))
    except ValidationError as exc:
        raise from_validation_error(f"{file} (sidecar {rel})", exc, prefix=f"{where}.edits") from None


def _document(path: Path) -> dict:
    """The scene file's JSON object, read only from a regular file of at most :data:`MAX_SCENE_BYTES`."""
    file = str(path)
    try:
        if not path.exists():
            raise SceneError(file, [Issue("", "file not found")])
        if not path.is_file():
            raise SceneError(file, [Issue("", "not a regular file")])
        with path.open("rb") as f:
            data = f.read(MAX_SCENE_BYTES + 1)
        if len(data) > MAX_SCENE_BYTES:
            limit = f"{MAX_SCENE_BYTES // 2**20} MiB"
            raise SceneError(file, [Issue("", f"larger than {limit}: put large edit lists in .npz sidecars")])
        text = data.decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(file, [Issue("", f"cannot read: {exc}")]) from None
    doc = parse_json(text, file, oversized=True)
    if not isinstance(doc, dict):
        raise SceneError(file, [Issue("", "must be a JSON object")])
    return doc


def load(path: str | os.PathLike) -> Scene:
    """Read and validate a scene file (and its sidecars); raises :class:`SceneError` naming file and field."""
    path = Path(path)
    file, folder = str(path), path.parent
    doc = _document(path)
    models = doc.get("models")
    if isinstance(models, list):
        for i, m in enumerate(models):
            if isinstance(m, dict) and isinstance(m.get("edits_file"), str):
                if m.get("edits"):
                    raise SceneError(file, [Issue(f"models[{i}].edits", "give edits or edits_file, not both")])
                try:
                    relative_path(m["edits_file"])
                except ValueError as exc:
                    raise SceneError(file, [Issue(f"models[{i}].edits_file", str(exc))]) from None
                m["edits"] = _read_sidecar(file, folder, f"models[{i}]", m["edits_file"])
    try:
        scene = Scene.model_validate(doc)
    except ValidationError as exc:
        raise from_validation_error(file, exc) from None
    env = scene.environment
    if env.sidecar is not None:
        field, path = f"environment.{env.sidecar}", getattr(env, env.sidecar)
        target = _inside(folder, path)
        if target is None:
            raise SceneError(file, [Issue(field, "must stay inside the scene file's folder")])
        if not target.is_file():
            raise SceneError(file, [Issue(field, f"environment map {path!r} not found")])
        problem = environment_map_problem(target)
        if problem is not None:
            raise SceneError(file, [Issue(field, f"environment map {path!r}: {problem}")])
    textures = texture_issues(scene, folder)
    if textures:
        raise SceneError(file, textures)
    return scene


MAX_ENVIRONMENT_TEXELS = 1 << 26  # 8192 × 8192: 768 MiB of float32 RGB


def environment_map_problem(path: Path) -> str | None:
    """Why the EXR file at ``path`` is no environment map (unreadable, damaged, without R, G and B, or above
    :data:`MAX_ENVIRONMENT_TEXELS`, read from the header before any pixel), or None: its pixels are all read, so a
    truncated file is found here and not inside a renderer. Answered once per file version (its path, size and
    modification time): the scene's loading and the ground truth's support check ask about the same file."""
    stat = Path(path).stat()
    return _environment_map_problem(str(path), stat.st_size, stat.st_mtime_ns)


@functools.lru_cache(maxsize=16)
def _environment_map_problem(path: str, size: int, mtime_ns: int) -> str | None:
    try:
        w, h, channels = exr_size(path)
        missing = [c for c in "RGB" if c not in channels]
        if missing:
            return f"has no {', '.join(missing)} channel"
        if w * h > MAX_ENVIRONMENT_TEXELS:
            return f"{w}×{h} texels, more than the {MAX_ENVIRONMENT_TEXELS:,} an environment map may have"
        read_exr(path)
    except ClaybenchError:
        return "not a readable OpenEXR file (damaged or truncated)"
    return None


def to_json(scene: Scene) -> str:
    """The scene document; models with ``edits_file`` leave their edits to the sidecar."""
    doc = scene.model_dump(mode="json")
    for m_doc, m in zip(doc["models"], scene.models, strict=True):
        if m.edits_file is not None:
            del m_doc["edits"]
    return json.dumps(doc, indent=1) + "\n"


def save(scene: Scene, path: str | os.PathLike, overwrite: bool = False) -> list[Path]:
    """Write the scene file and its sidecars; returns the paths written. Refuses to replace files unless asked."""
    path = Path(path)
    sidecars = [(path.parent / m.edits_file, m) for m in scene.models if m.edits_file is not None]
    targets = [path] + [p for p, _ in sidecars]
    check_targets(targets, overwrite)
    text = to_json(scene)
    for target, model in sidecars:
        atomic_write(target, lambda tmp, m=model: EditColumns.from_edits(m.edits).save_npz(tmp))
    atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return targets

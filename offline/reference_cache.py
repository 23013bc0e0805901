"""Cached reference sets: ``claybench score`` renders the ground truth of a scene once per set of render settings.

Key: SHA-256 of the scene document (every field, edits included), the bytes of an environment map if it has one,
and the render settings (spp, seeds, depth, AO distance, mesh factor, image scale). Folders live in
``$CLAYBENCH_CACHE/references/<key>`` and hold what ``claybench gt`` writes; a folder counts as cached once its
``reference.json`` exists (it is written last).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from shared_scene.scene import Scene

from .mesh_cache import cache_dir

REFERENCE_CACHE_FORMAT = 1


def reference_key(scene: Scene, folder: Path, settings: dict) -> str:
    digest = hashlib.sha256(f"claybench-reference-{REFERENCE_CACHE_FORMAT}".encode())
    digest.update(scene.model_dump_json().encode())
    if scene.environment.type == "envmap":
        digest.update((folder / scene.environment.path).read_bytes())
    digest.update(json.dumps(settings, sort_keys=True).encode())
    return digest.hexdigest()[:24]


def reference_dir(key: str) -> Path:
    return cache_dir().parent / "references" / key


def is_cached(folder: Path) -> bool:
    return (folder / "reference.json").is_file()

"""Cached reference sets: ``claybench score`` renders the ground truth of a scene once per :class:`ReferenceSettings`.

Key: SHA-256 of the scene document (every field, edits included), the bytes of an environment map if it has one,
and ``settings.key()``: the object that steers the render names its result, so the two cannot disagree. The key
also holds :data:`REFERENCE_CACHE_FORMAT`, raised whenever a set's content changes (its stages), so that an entry
written before is never taken for a complete set now. Folders live
in :func:`shared_scene.cache.cache_folder` ``("references")/<key>`` and hold what ``claybench gt`` writes; a folder
counts as cached once its ``reference.json`` exists (it is written last, :func:`offline.io.is_complete`).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from shared_scene.cache import KEY_DIGITS, cache_folder
from shared_scene.scene import Scene
from shared_scene.splat_brush import texture_fields

from .settings import ReferenceSettings

# 2: the unscaled scene and the settings record (with its scale) make the key; 3: a set holds the indirect stage and
# the residual's variance, so an entry from before (a set lacking them) is never served for a new one.
REFERENCE_CACHE_FORMAT = 3


def reference_key(scene: Scene, settings: ReferenceSettings, folder: Path) -> str:
    """The cache key of ``scene``'s reference set under ``settings`` (``folder`` holds its sidecars)."""
    digest = hashlib.sha256(f"claybench-reference-{REFERENCE_CACHE_FORMAT}".encode())
    digest.update(scene.model_dump_json().encode())
    env = scene.environment
    if env.sidecar is not None:
        digest.update((Path(folder) / getattr(env, env.sidecar)).read_bytes())
    for _, path in texture_fields(scene):
        digest.update((Path(folder) / path).read_bytes())
    digest.update(settings.key().encode())
    return digest.hexdigest()[:KEY_DIGITS]


def reference_folder(scene: Scene, settings: ReferenceSettings, folder: Path) -> Path:
    """Where the cached reference set of ``scene`` under ``settings`` lives."""
    return cache_folder("references") / reference_key(scene, settings, folder)

"""Shared pytest configuration."""

from __future__ import annotations

import os

import pytest
from hypothesis import settings

# CI replays the same examples every run (reproducible verdicts); local runs keep exploring new ones.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture(autouse=True, scope="session")
def _private_mesh_cache(tmp_path_factory):
    """Tests mesh into a cache of their own, never the user's ``~/.cache/claybench``."""
    mp = pytest.MonkeyPatch()
    mp.setenv("CLAYBENCH_CACHE", str(tmp_path_factory.mktemp("claybench-cache")))
    yield
    mp.undo()

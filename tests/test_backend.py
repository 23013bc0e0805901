"""The backend is chosen in one place, and an unusable libLLVM gives the install sentence, never a crash."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import drjit as dr
import pytest

from shared_scene import backend


@pytest.fixture
def fresh_selection():
    backend.select.cache_clear()
    yield
    backend.select.cache_clear()


def test_selected_backend_matches_mitsuba_variant():
    b = backend.select()
    assert b.mitsuba_variant == f"{b.name}_ad_rgb"
    assert b.module.Float.__module__.startswith(f"drjit.{b.name}")


def test_old_llvm_is_refused_with_the_install_sentence(monkeypatch, fresh_selection):
    monkeypatch.setenv("CLAYBENCH_BACKEND", "llvm")
    monkeypatch.setattr(dr.detail, "llvm_version", lambda: (15, 0, 6))
    with pytest.raises(backend.BackendUnavailable, match=r"found libLLVM 15\.0\.6.*apt-get install -y libllvm19"):
        backend.select()


def test_unknown_forced_backend(monkeypatch, fresh_selection):
    monkeypatch.setenv("CLAYBENCH_BACKEND", "metal")
    with pytest.raises(backend.BackendUnavailable, match="expected 'llvm' or 'cuda'"):
        backend.select()


OLD_LLVM = sorted(Path("/usr/lib/x86_64-linux-gnu").glob("libLLVM-1[456].so.1"))


@pytest.mark.skipif(not OLD_LLVM, reason="no libLLVM 14-16 on this machine to reproduce the crash with")
def test_cli_with_an_old_libllvm_exits_2_instead_of_aborting(tmp_path):
    """Dr.Jit on libLLVM 15 aborts (SIGABRT) at the first float minimum; claybench must stop before that."""
    env = dict(os.environ, DRJIT_LIBLLVM_PATH=str(OLD_LLVM[-1]), CLAYBENCH_BACKEND="llvm")
    run = subprocess.run(
        [sys.executable, "-m", "claybench.cli", "demo", "--out", str(tmp_path)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 2, run.stderr
    assert "libllvm19" in run.stderr and "Traceback" not in run.stderr
    assert not any(tmp_path.iterdir())

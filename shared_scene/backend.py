"""The one place that chooses the Dr.Jit backend.

CUDA when a GPU is present, LLVM otherwise (``CLAYBENCH_BACKEND=llvm|cuda`` forces one). The matching Mitsuba
variant (``cuda_ad_rgb`` / ``llvm_ad_rgb``) uses the same array types, so realtime and offline code exchange
arrays without conversion. Dr.Jit 1.5 on libLLVM 14-16 aborts the process at the first float ``dr.minimum``;
:func:`select` checks the version before any kernel is compiled and raises :class:`BackendUnavailable` instead.
"""

from __future__ import annotations

import functools
import os
import types
from dataclasses import dataclass

import drjit as dr

MIN_LLVM = (17,)

LLVM_ADVICE = (
    "Dr.Jit's LLVM backend needs libLLVM 17 or newer (14-16 crash at the first float minimum): "
    "install it with 'apt-get install -y libllvm19' on Debian, or your system's libLLVM >= 17 package, "
    "or set DRJIT_LIBLLVM_PATH to such a library."
)


class BackendUnavailable(RuntimeError):
    """No usable Dr.Jit backend; the message says what to install."""


@dataclass(frozen=True)
class Backend:
    name: str  # "cuda" or "llvm"
    jit: dr.JitBackend
    module: types.ModuleType  # drjit.cuda.ad or drjit.llvm.ad
    mitsuba_variant: str


def _llvm() -> Backend:
    if not dr.has_backend(dr.JitBackend.LLVM):
        raise BackendUnavailable("no libLLVM could be loaded. " + LLVM_ADVICE)
    version = tuple(dr.detail.llvm_version())
    if version < MIN_LLVM:
        found = ".".join(str(v) for v in version)
        raise BackendUnavailable(f"found libLLVM {found}. " + LLVM_ADVICE)
    import drjit.llvm.ad as module

    return Backend("llvm", dr.JitBackend.LLVM, module, "llvm_ad_rgb")


def _cuda() -> Backend:
    if not dr.has_backend(dr.JitBackend.CUDA):
        raise BackendUnavailable("CLAYBENCH_BACKEND=cuda, but no CUDA device is available")
    import drjit.cuda.ad as module

    return Backend("cuda", dr.JitBackend.CUDA, module, "cuda_ad_rgb")


@functools.cache
def select() -> Backend:
    """The backend for this process (cached). Raises :class:`BackendUnavailable` with install advice."""
    forced = os.environ.get("CLAYBENCH_BACKEND", "").strip().lower()
    if forced == "llvm":
        return _llvm()
    if forced == "cuda":
        return _cuda()
    if forced:
        raise BackendUnavailable(f"CLAYBENCH_BACKEND={forced!r}: expected 'llvm' or 'cuda'")
    if dr.has_backend(dr.JitBackend.CUDA):
        return _cuda()
    return _llvm()


def array_module() -> types.ModuleType:
    """The Dr.Jit AD array namespace of the selected backend (``Float``, ``UInt32``, ``Array3f`` …)."""
    return select().module

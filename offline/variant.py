"""The Mitsuba variant matching the Dr.Jit backend (``llvm_ad_rgb`` or ``cuda_ad_rgb``), set once."""

from __future__ import annotations

import mitsuba as mi

from shared_scene.backend import select


def mitsuba_variant() -> str:
    """Set (once) and return the Mitsuba variant matching the Dr.Jit backend."""
    variant = select().mitsuba_variant
    if mi.variant() != variant:
        mi.set_variant(variant)
    return variant

"""Deterministic randomness for the realtime path: every random choice is a hash of (seed, frame, what it is for).

``hash32`` is Wellons' "lowbias32" integer finaliser (bias 0.17 %: every output bit flips with probability
≈ ½ when one input bit flips). ``uniform(*keys)`` chains it over its keys and maps the top 24 bits to
``[0, 1)``. Frame jitter is the Halton (2, 3) point of the frame index, Cranley–Patterson rotated by the seed, so
sub-pixel offsets of consecutive frames are stratified (what TAA needs) and different seeds differ.
"""

from __future__ import annotations

import math

import drjit as dr

from shared_scene.backend import array_module

_m = array_module()
UInt32, Float, Array3f = _m.UInt32, _m.Float, _m.Array3f


def hash32(x):
    """lowbias32 of UInt32 arrays (or Python ints, giving an int)."""
    if isinstance(x, int):
        x &= 0xFFFFFFFF
        x ^= x >> 16
        x = (x * 0x7FEB352D) & 0xFFFFFFFF
        x ^= x >> 15
        x = (x * 0x846CA68B) & 0xFFFFFFFF
        return x ^ (x >> 16)
    x = UInt32(x)
    x ^= x >> 16
    x *= 0x7FEB352D
    x ^= x >> 15
    x *= 0x846CA68B
    return x ^ (x >> 16)


def mix(*keys):
    """One hash of several keys (ints or UInt32 arrays), each folded in turn."""
    h = 0x9E3779B9
    for k in keys:
        h = hash32(h ^ (k & 0xFFFFFFFF) if isinstance(k, int) else UInt32(h) ^ k)
    return h


def run_keys(seed: int, frame: int):
    """``seed`` and ``frame`` as opaque UInt32 keys: hashed as Python ints they would be folded into the kernel as
    constants, and every new seed or frame would compile it anew."""
    return dr.opaque(UInt32, seed & 0xFFFFFFFF), dr.opaque(UInt32, frame & 0xFFFFFFFF)


def uniform(*keys):
    """A uniform Float in [0, 1) per lane from the keys (24 bits of :func:`mix`)."""
    return Float(mix(*keys) >> 8) * (1.0 / (1 << 24))


def cosine_hemisphere(u1, u2):
    """A direction about +z with density cos θ / π from a square sample (Malley: a uniform point of the unit disk
    lifted to the hemisphere): ``(√u₁ cos 2πu₂, √u₁ sin 2πu₂, √(1 − u₁))``."""
    r = dr.sqrt(u1)
    sn, cs = dr.sincos(2.0 * math.pi * u2)
    return Array3f(r * cs, r * sn, dr.safe_sqrt(1.0 - u1))


def radical_inverse(i: int, base: int) -> float:
    """Van der Corput radical inverse of ``i`` in ``base``."""
    out, scale = 0.0, 1.0 / base
    while i:
        i, digit = divmod(i, base)
        out += digit * scale
        scale /= base
    return out


def frame_jitter(seed: int, frame: int) -> tuple[float, float]:
    """Sub-pixel offset in [-½, ½)² of ``frame``: Halton (2, 3) of ``frame + 1``, rotated by the seed."""
    rotation = (mix(seed, 1) / 2**32, mix(seed, 2) / 2**32)
    return tuple((radical_inverse(frame + 1, b) + r) % 1.0 - 0.5 for b, r in zip((2, 3), rotation, strict=True))

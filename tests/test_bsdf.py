"""The shared BSDF equals Mitsuba's own ``principled`` (metallic 0, specular 0.5), the ground truth's material."""

from __future__ import annotations

import mitsuba as mi
import numpy as np

from offline.variant import mitsuba_variant
from shared_scene.backend import array_module
from shared_scene.bsdf import fresnel_dielectric, principled_eval

mitsuba_variant()
_m = array_module()
N = 12_000


def directions(rng, n, grazing: float) -> np.ndarray:
    """Unit vectors of the upper hemisphere, a fraction ``grazing`` of them within 0.5° of the horizon, a few below
    it (where the BSDF is 0)."""
    cos = rng.uniform(-0.05, 1.0, n)
    cos[: int(grazing * n)] = rng.uniform(0.0, np.sin(np.radians(0.5)), int(grazing * n))
    phi = rng.uniform(0, 2 * np.pi, n)
    sin = np.sqrt(1 - cos**2)
    return np.stack([sin * np.cos(phi), sin * np.sin(phi), cos], -1)


def dr3(a: np.ndarray):
    return _m.Array3f(*(_m.Float(np.ascontiguousarray(a[:, i], dtype=np.float32)) for i in range(3)))


def texels(data: np.ndarray) -> dict:
    """A 1-row bitmap texture whose texel i (u = (i + 0.5) / N) holds sample i's value, unfiltered."""
    tensor = mi.TensorXf(np.ascontiguousarray(data, dtype=np.float32))
    return {"type": "bitmap", "data": tensor, "raw": True, "filter_type": "nearest", "wrap_mode": "clamp"}


def test_principled_eval_matches_mitsuba():
    """12,000 random (wi, wo, albedo, roughness), grazing angles, roughness 0 and 1 and mirror directions among
    them: within 1e-5 relative, or 1e-6 absolute near 0."""
    rng = np.random.default_rng(11)
    wi, wo = directions(rng, N, 0.05), directions(rng, N, 0.05)
    wo[:200] = wi[:200] * np.array([-1, -1, 1])  # the mirror direction: the peak of a smooth lobe
    albedo = rng.uniform(0, 1, (N, 3))
    roughness = rng.uniform(0, 1, N)
    roughness[:300], roughness[300:600] = 0.0, 1.0
    texel = (np.arange(N) + 0.5) / N
    bsdf = mi.load_dict(
        {
            "type": "principled",
            "base_color": texels(albedo[None]),
            "roughness": texels(roughness[None, :, None]),
            "metallic": 0.0,
            "specular": 0.5,
        }
    )
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(*np.ascontiguousarray(wi.T, dtype=np.float32))
    si.uv = mi.Point2f(np.float32(texel), np.full(N, 0.5, dtype=np.float32))
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    expected = np.stack(
        [np.asarray(c) for c in bsdf.eval(mi.BSDFContext(), si, mi.Vector3f(*wo.T.astype(np.float32)))], -1
    )
    got = principled_eval(dr3(wi), dr3(wo), dr3(albedo), _m.Float(roughness.astype(np.float32)))
    got = np.stack([c.numpy() for c in got], -1)
    assert np.all(np.isfinite(got))
    below = (wi[:, 2] <= 0) | (wo[:, 2] <= 0)
    assert np.all(got[below] == 0) and np.all(expected[below] == 0)
    close = np.abs(got - expected) <= np.maximum(1e-5 * np.abs(expected), 1e-6)
    assert close.mean() == 1.0, f"{(~close).sum()} values differ, worst {np.abs(got - expected).max():.3g}"
    assert (expected[:200].max(-1) > 1.0).any()  # the smooth peaks were sampled


def test_fresnel_is_the_dielectric_closed_form():
    """Normal incidence ((η - 1) / (η + 1))², total internal reflection from inside past the critical angle, and
    Mitsuba's own ``mi.fresnel``."""
    cos = np.linspace(-1, 1, 2001)
    got = fresnel_dielectric(_m.Float(cos.astype(np.float32)), 1.5).numpy()
    assert abs(got[-1] - 0.04) < 1e-6 and abs(got[0] - 0.04) < 1e-6
    critical = np.sqrt(1 - (1 / 1.5) ** 2)
    assert np.all(got[(cos < 0) & (np.abs(cos) < critical - 1e-3)] == 1.0)
    ref = np.asarray(mi.fresnel(mi.Float(cos.astype(np.float32)), 1.5)[0])
    np.testing.assert_allclose(got, ref, atol=1e-6)

"""The SDF field (shared_scene.sdf / shared_scene.field) against an independent float64 reference.

``reference_field`` knows the primitives only from their geometric definitions (membership predicates) and the
field only from the contract in the ``shared_scene.field`` docstring. The tests here check that

* exact primitives are the Euclidean distance found by brute-force closest-point sampling of their surface,
* bound primitives never over-estimate it, and the stroke is exact outside,
* every primitive and a blended multi-edit field are 1-Lipschitz,
* smin / smax / blend_weight are the documented formulas,
* the whole fold (distance, albedo, roughness) equals the reference fold on random models (hypothesis),
* paint, subtract and far-away adds touch exactly what the contract says they touch.

Library defects not fixed yet go into ``KNOWN_BAD`` (case → reason): those cases run as ``xfail(strict=True)``,
so they flag themselves (XPASS → failure) once fixed. None is open: the pyramid's base face and the spindle
torus, both found by these tests, are fixed in the library.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from reference_field import (
    SurfaceCloud,
    f32,
    inside,
    local_box,
    local_distance,
    quaternion_matrix,
    ref_blend_weight,
    ref_smax,
    ref_smin,
    reference_fold,
    stroke_excess,
)

from shared_scene.backend import array_module
from shared_scene.field import EditTable, blend_weight, evaluate_points, smax, smin
from shared_scene.primitives import (
    OPERATIONS,
    PRIMITIVES,
    Biscuit,
    Cone,
    Cuboid,
    Cylinder,
    Ellipsoid,
    Markoid,
    Pyramid,
    Stroke,
    Torus,
    TriangularPrism,
)

F32_EPS = 2e-6  # float32 slack on a local distance of order 1 (coordinates and parameters are float32)
LATTICE = 130  # brute-force lattice lines across the largest extent of the local box


def field(edits, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Dr.Jit field of ``edits`` at ``points`` (float32 in, float64 out)."""
    table = EditTable.of(list(edits))
    d, albedo, rough = evaluate_points(table, np.asarray(points, dtype=np.float32))
    return d.astype(np.float64), albedo.astype(np.float64), rough.astype(np.float64)


def unit_vectors(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


# --------------------------------------------------------------------------------------------------------------
# primitive cases (local frame, identity transform)
# --------------------------------------------------------------------------------------------------------------

EXACT_CASES = {
    "sphere": Ellipsoid(radii=(0.4, 0.4, 0.4)),
    "cuboid_sharp": Cuboid(half_extents=(0.5, 0.3, 0.2)),
    "cuboid_rounded": Cuboid(half_extents=(0.5, 0.3, 0.2), rounding=0.1),
    "cuboid_fully_rounded": Cuboid(half_extents=(0.35, 0.2, 0.25), rounding=0.2),
    "cylinder_sharp": Cylinder(radius=0.4, half_height=0.3),
    "cylinder_rounded": Cylinder(radius=0.4, half_height=0.3, rounding=0.12),
    "cone_apex_top": Cone(radius_bottom=0.5, radius_top=0.0, half_height=0.4),
    "cone_apex_bottom": Cone(radius_bottom=0.0, radius_top=0.3, half_height=0.5),
    "cone_frustum": Cone(radius_bottom=0.2, radius_top=0.45, half_height=0.3),
    "torus": Torus(major_radius=0.4, minor_radius=0.1),
    "torus_thin": Torus(major_radius=0.4, minor_radius=0.03),
    "biscuit": Biscuit(radius=0.5, half_thickness=0.1),
    "biscuit_sphere": Biscuit(radius=0.3, half_thickness=0.3),
    "prism": TriangularPrism(half_width=0.5, height=0.8, half_depth=0.3),
    "prism_tall": TriangularPrism(half_width=0.2, height=0.9, half_depth=0.1),
    "pyramid": Pyramid(half_base=0.5, height=0.8),
    "pyramid_flat": Pyramid(half_base=0.6, height=0.3),
}
# case -> reason, for library defects not fixed yet: such cases run as xfail(strict=True) (none open now; the
# pyramid's base face and the spindle torus were caught by these tests and fixed in the library)
KNOWN_BAD: dict[str, str] = {}

CURVED_STROKE = ((-0.4, -0.3, 0.0), (-0.7, 0.7, 0.2), (0.7, 0.7, -0.2), (0.4, -0.3, 0.0))
HAIRPIN_STROKE = ((-0.2, 0.0, 0.0), (0.9, 0.45, 0.0), (0.9, -0.45, 0.05), (-0.2, 0.05, 0.1))
BOUND_CASES = {
    "ellipsoid": Ellipsoid(radii=(0.5, 0.2, 0.3)),
    "ellipsoid_flat": Ellipsoid(radii=(0.6, 0.05, 0.35)),
    "markoid_2_5_12": Markoid(radii=(0.5, 0.3, 0.4), powers=(2.0, 5.0, 12.0)),
    "markoid_16_2_3": Markoid(radii=(0.4, 0.45, 0.2), powers=(16.0, 2.0, 3.0)),
    "stroke_curved": Stroke(points=CURVED_STROKE, radii=(0.15, 0.03)),
    "stroke_hairpin": Stroke(points=HAIRPIN_STROKE, radii=(0.15, 0.03)),
}
ALL_CASES = {**EXACT_CASES, **BOUND_CASES}


def _params(cases, bad=KNOWN_BAD):
    return [
        pytest.param(k, marks=pytest.mark.xfail(strict=True, reason=bad[k])) if k in bad else pytest.param(k)
        for k in cases
    ]


@functools.cache
def cloud(case: str) -> SurfaceCloud:
    edit = ALL_CASES[case]
    lo, hi = local_box(edit)
    h = float(np.max(hi - lo)) / LATTICE
    # along the lines: well below the thinnest wall (the 0.03-radius torus tube / stroke tip, the 0.05 ellipsoid)
    return SurfaceCloud(edit, h=h, h_line=min(3.0 * h, 0.015))


@functools.cache
def brute_queries(case: str):
    """Local query points (float32-exact) and their brute-force signed distances.

    Uniform points in the box grown by 30 %, points within 4 % of the extent of random surface samples, points
    within 2e-3 of the surface and far points at twice the extent.
    """
    cl = cloud(case)
    lo, hi = local_box(ALL_CASES[case])
    ext = float(np.max(hi - lo))
    rng = np.random.default_rng(sum(map(ord, case)))
    centre = 0.5 * (lo + hi)
    surf = cl.points[rng.integers(0, len(cl), 200)] + cl.center
    q = np.concatenate(
        [
            centre + rng.uniform(-0.65, 0.65, (160, 3)) * (hi - lo),
            surf[:160] + unit_vectors(rng, 160) * rng.uniform(0, 0.04 * ext, (160, 1)),
            surf[160:] + unit_vectors(rng, 40) * rng.uniform(0, 2e-3, (40, 1)),
            centre + unit_vectors(rng, 16) * 2.0 * ext,
        ]
    )
    q = f32(q)
    return q, cl.signed(q)


def _check_sign(edit, q, d, d_brute):
    """Where the brute-force distance is clearly nonzero, d < 0 exactly on the membership predicate."""
    clear = np.abs(d_brute) > 1e-5
    member = inside(edit, q)
    wrong = clear & ((d < 0) != member)
    assert not wrong.any(), f"sign disagrees with membership at {q[wrong][:5]} (d={d[wrong][:5]})"
    assert member.sum() >= 40 and (~member).sum() >= 40, "queries must cover inside and outside"


@pytest.mark.parametrize("case", _params(EXACT_CASES))
def test_exact_primitive_equals_brute_force_distance(case):
    """Exact primitives are the Euclidean distance to their surface, sign from membership.

    The brute-force cloud lies on the surface, so the true distance is never above ``d_brute`` (tight, float32
    slack only) and at most the covering radius ``COVER·h`` below it. Both inequalities are checked, the upper
    one to 2e-6: an over-estimate anywhere (sphere tracing would overshoot) fails, and so does any bound that
    is not exact by more than the sampling resolution.
    """
    edit = EXACT_CASES[case]
    q, d_brute = brute_queries(case)
    d = field([edit], q)[0]
    res = cloud(case).resolution
    over = np.abs(d) - np.abs(d_brute)
    assert over.max() <= F32_EPS, f"over-estimates by {over.max():.3g} at {q[np.argmax(over)]}"
    assert over.min() >= -res, f"under-estimates by {-over.min():.3g} (> {res:.3g}) at {q[np.argmin(over)]}"
    _check_sign(edit, q, d, d_brute)


@pytest.mark.parametrize("case", _params(ALL_CASES, bad={}))
def test_reference_closed_forms_agree_with_brute_force(case):
    """The reference's own closed forms (used for the fold test) are validated by its brute-force sampler.

    Exact ones to within the sampling resolution on both sides; the documented bounds (ellipsoid, markoid)
    never over-estimate; the stroke form is exact outside. This keeps the reference honest, independently of
    the library.
    """
    edit = ALL_CASES[case]
    q, d_brute = brute_queries(case)
    d = local_distance(edit, q)
    over = np.abs(d) - np.abs(d_brute)
    assert over.max() <= 1e-8
    exact = np.ones(len(q), bool) if edit.EXACT or case == "sphere" else np.zeros(len(q), bool)
    if edit.type == "stroke":
        exact = ~inside(edit, q)
    assert over[exact].min(initial=0.0) >= -cloud(case).resolution
    _check_sign(edit, q, d, d_brute)


@pytest.mark.parametrize("case", list(BOUND_CASES))
def test_bound_primitive_never_overestimates(case):
    """Bound primitives (non-sphere ellipsoid, mixed-power markoid, curved stroke) satisfy |d| ≤ true distance.

    Checked against the brute-force distance (which is never below the true one) to float32 slack, with the sign
    matching membership; a bound that overshoots anywhere, inside or out, fails.
    """
    edit = BOUND_CASES[case]
    q, d_brute = brute_queries(case)
    d = field([edit], q)[0]
    over = np.abs(d) - np.abs(d_brute)
    assert over.max() <= F32_EPS, f"over-estimates by {over.max():.3g} at {q[np.argmax(over)]}"
    _check_sign(edit, q, d, d_brute)


@pytest.mark.parametrize("case", ["stroke_curved", "stroke_hairpin"])
def test_stroke_is_exact_outside(case):
    """The stroke is the distance to the union of balls along its 16 chords: exact outside, min form inside.

    Outside it must match the brute-force distance within the sampling resolution (and never exceed it); at
    every point it must equal the reference ``min_t |p - c(t)| - r(t)`` over the chords (an independent closed
    minimisation) to float32 tolerance, which pins the radius law (linear in t) and the chord sampling.
    """
    edit = BOUND_CASES[case]
    q, d_brute = brute_queries(case)
    d = field([edit], q)[0]
    out = ~inside(edit, q)
    assert out.sum() >= 100
    err = d[out] - d_brute[out]
    assert err.max() <= F32_EPS and err.min() >= -cloud(case).resolution
    np.testing.assert_allclose(
        d, stroke_excess({k: f32(getattr(edit, k)) for k in ("points", "radii")}, q), atol=F32_EPS, rtol=0
    )


# --------------------------------------------------------------------------------------------------------------
# 1-Lipschitz
# --------------------------------------------------------------------------------------------------------------

BLENDED_MODEL = [
    Ellipsoid(radii=(0.5, 0.35, 0.4), albedo=(0.9, 0.2, 0.1)),
    Cuboid(
        half_extents=(0.3, 0.2, 0.25),
        rounding=0.05,
        translation=(0.45, 0.1, 0.0),
        blend=0.2,
        rotation=(0.9, 0.1, 0.3, -0.2),
        scale=1.3,
        albedo=(0.1, 0.8, 0.2),
    ),
    Torus(major_radius=0.3, minor_radius=0.06, translation=(-0.2, 0.3, 0.1), rotation=(0.6, 0.8, 0.0, 0.0)),
    Cylinder(
        radius=0.15,
        half_height=0.6,
        rounding=0.05,
        op="subtract",
        blend=0.1,
        translation=(0.1, 0.0, 0.2),
        rotation=(0.7, 0.0, 0.0, 0.7),
    ),
    Stroke(points=CURVED_STROKE, radii=(0.12, 0.04), scale=0.8, translation=(0.0, -0.4, 0.1), blend=0.15),
    Markoid(radii=(0.2, 0.3, 0.2), powers=(2.0, 8.0, 4.0), translation=(-0.5, -0.1, -0.2), blend=0.05, scale=1.5),
    Cone(radius_bottom=0.3, radius_top=0.0, half_height=0.3, op="subtract", translation=(0.3, 0.4, 0.3)),
    Biscuit(radius=0.4, half_thickness=0.08, op="paint", blend=0.1, albedo=(0.2, 0.2, 0.9)),
    TriangularPrism(
        half_width=0.2,
        height=0.5,
        half_depth=0.15,
        translation=(-0.3, -0.4, 0.4),
        blend=0.1,
        rotation=(0.3, 0.2, 0.9, 0.1),
        scale=0.7,
    ),
]
assert {e.op for e in BLENDED_MODEL} == set(OPERATIONS)


@pytest.mark.parametrize("case", _params([*ALL_CASES, "blended_model"]))
def test_field_is_1_lipschitz(case):
    """|f(p) - f(q)| ≤ |p - q|·(1 + 1e-4) + 1e-6 for random pairs: far pairs, and close pairs (1e-4 … 3e-2
    apart) both uniform and concentrated near the surface, where edges and blends live. Covers every primitive
    case and a model with soft and hard adds, subtracts, a paint and rotated / scaled edits."""
    rng = np.random.default_rng(sum(map(ord, case)) + 7)
    if case == "blended_model":
        edits, lo, hi = BLENDED_MODEL, np.full(3, -1.2), np.full(3, 1.2)
    else:
        edits = [ALL_CASES[case]]
        lo, hi = local_box(edits[0])
        lo, hi = lo - 0.25 * (hi - lo), hi + 0.25 * (hi - lo)
    cand = rng.uniform(lo, hi, (20000, 3))
    d_cand = field(edits, cand)[0]
    near = cand[np.argsort(np.abs(d_cand))[:4000]]  # closest to the zero set
    p = np.concatenate([rng.uniform(lo, hi, (4000, 3)), rng.uniform(lo, hi, (4000, 3)), near])
    step = unit_vectors(rng, 8000) * 10.0 ** rng.uniform(-4, -1.5, (8000, 1))
    q = np.concatenate([rng.uniform(lo, hi, (4000, 3)), p[4000:] + step])
    p, q = f32(p), f32(q)
    f = field(edits, np.concatenate([p, q]))[0]
    fp, fq = f[: len(p)], f[len(p) :]
    dist = np.linalg.norm(p - q, axis=1)
    excess = np.abs(fp - fq) - (dist * (1 + 1e-4) + 1e-6)
    i = np.argmax(excess)
    assert excess[i] <= 0, f"|f(p)-f(q)| = {abs(fp[i] - fq[i]):.4g} > |p-q| = {dist[i]:.4g} at p={p[i]}, q={q[i]}"


# --------------------------------------------------------------------------------------------------------------
# smin / smax / blend_weight
# --------------------------------------------------------------------------------------------------------------

_m = array_module()


def _grid():
    v = np.linspace(-1.0, 1.0, 161)
    r = np.array([0.0, 0.05, 0.3, 1.0])
    a, b, rr = (x.ravel().astype(np.float32) for x in np.meshgrid(v, v, r, indexing="ij"))
    return a, b, rr, (len(v), len(v), len(r))


def _dr(fn, a, b, r):
    return np.asarray(fn(_m.Float(a), _m.Float(b), _m.Float(r)).numpy(), dtype=np.float64)


def test_smin_smax_formula():
    """smin is ``min(a, b) - max(r - |a - b|, 0)²/(4r)`` (plain min at r = 0) and smax = -smin(-a, -b):

    equal to the float64 formula; deviation from min exactly r/4 at a = b and within [0, r/4] everywhere; zero
    once |a - b| ≥ r; symmetric and nondecreasing in each argument; and +inf (the empty accumulator) is neutral.
    """
    a, b, r, shape = _grid()
    s, S = _dr(smin, a, b, r), _dr(smax, a, b, r)
    np.testing.assert_allclose(s, ref_smin(a, b, r), atol=1e-6, rtol=0)
    np.testing.assert_allclose(S, ref_smax(a, b, r), atol=1e-6, rtol=0)
    np.testing.assert_array_equal(S, -_dr(smin, -a, -b, r))
    dev = np.minimum(a, b) - s
    assert dev.min() >= -1e-7 and np.all(dev <= r / 4 + 1e-7)
    eq = a == b
    np.testing.assert_allclose(s[eq], (a - r / 4)[eq], atol=1e-7, rtol=0)
    assert np.abs(r[eq] / 4 - dev[eq]).max() <= 1e-7 and dev[eq].max() >= 0.25 - 1e-7
    far = np.abs(a.astype(np.float64) - b) >= r
    np.testing.assert_array_equal(s[far], np.minimum(a, b)[far])
    np.testing.assert_array_equal(s, _dr(smin, b, a, r))
    g = s.reshape(shape)
    assert np.diff(g, axis=0).min() >= -1e-7 and np.diff(g, axis=1).min() >= -1e-7
    for rv in (0.0, 0.2):
        ones = np.ones(3, np.float32)
        d = np.array([-0.5, 0.0, 2.0], np.float32)
        np.testing.assert_array_equal(_dr(smin, ones * np.inf, d, ones * rv), d)
        np.testing.assert_array_equal(_dr(smax, ones * np.inf, -d, ones * rv), ones * np.inf)


def test_blend_weight_formula():
    """blend_weight is ``clamp(0.5 + 0.5 (a - b)/r, 0, 1)``, a step (1 iff b < a) at r = 0:

    equal to the formula; exactly 0.5 at a = b for r > 0 and 0 at a = b for r = 0; saturated to exactly 0/1 once
    |a - b| ≥ r; nondecreasing in a, nonincreasing in b; 1 against an empty (+inf) accumulator.
    """
    a, b, r, shape = _grid()
    w = _dr(blend_weight, a, b, r)
    np.testing.assert_allclose(w, ref_blend_weight(a, b, r), atol=1e-6, rtol=0)
    eq = a == b
    np.testing.assert_array_equal(w[eq & (r > 0)], 0.5)
    np.testing.assert_array_equal(w[eq & (r == 0)], 0.0)
    hard = r == 0
    np.testing.assert_array_equal(w[hard], (b < a)[hard].astype(np.float64))
    diff = a.astype(np.float64) - b
    np.testing.assert_array_equal(w[(diff >= r) & ~hard], 1.0)
    np.testing.assert_array_equal(w[(diff <= -r) & ~hard], 0.0)
    assert ((w > 0) & (w < 1))[~hard].sum() > 1000  # the soft band is really soft
    g = w.reshape(shape)
    assert np.diff(g, axis=0).min() >= 0 and np.diff(g, axis=1).max() <= 0
    ones = np.ones(2, np.float32)
    np.testing.assert_array_equal(_dr(blend_weight, ones * np.inf, ones * 0.3, np.array([0.0, 0.1], np.float32)), 1.0)


# --------------------------------------------------------------------------------------------------------------
# the fold against the reference (hypothesis)
# --------------------------------------------------------------------------------------------------------------

FOLD_PRIMITIVES = PRIMITIVES

_len = st.floats(0.05, 0.6)
_frac = st.one_of(st.just(0.0), st.just(1.0), st.floats(0.0, 1.0))


@st.composite
def _shape(draw, cls):
    if cls is Ellipsoid:
        r = draw(st.tuples(_len, _len, _len))
        return {"radii": r if draw(st.booleans()) else (r[0],) * 3}
    if cls is Cuboid:
        h = draw(st.tuples(_len, _len, _len))
        return {"half_extents": h, "rounding": draw(_frac) * min(h)}
    if cls is Cylinder:
        r, h = draw(_len), draw(_len)
        return {"radius": r, "half_height": h, "rounding": draw(_frac) * min(r, h)}
    if cls is Cone:
        rb, rt = draw(st.one_of(st.just(0.0), _len)), draw(st.one_of(st.just(0.0), _len))
        return {"radius_bottom": rb if max(rb, rt) > 0 else 0.3, "radius_top": rt, "half_height": draw(_len)}
    if cls is Torus:
        major = draw(_len)
        return {"major_radius": major, "minor_radius": draw(st.floats(0.05, 1.0)) * major}  # ring tori only
    if cls is Biscuit:
        r = draw(_len)
        return {"radius": r, "half_thickness": draw(st.floats(0.05, 1.0)) * r}
    if cls is Markoid:
        return {"radii": draw(st.tuples(_len, _len, _len)), "powers": draw(st.tuples(*[st.floats(2.0, 16.0)] * 3))}
    if cls is TriangularPrism:
        return {"half_width": draw(_len), "height": draw(st.floats(0.1, 1.0)), "half_depth": draw(_len)}
    if cls is Pyramid:
        return {"half_base": draw(_len), "height": draw(st.floats(0.1, 1.0))}
    if cls is Stroke:
        pt = st.tuples(*[st.floats(-0.6, 0.6)] * 3)
        radius = st.floats(0.02, 0.25)
        return {"points": draw(st.tuples(pt, pt, pt, pt)), "radii": draw(st.tuples(radius, radius))}
    raise AssertionError(cls)


@st.composite
def edits(draw, primitives=FOLD_PRIMITIVES):
    cls = draw(st.sampled_from(primitives))
    unit = st.floats(0.0, 1.0)
    quat = st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(lambda q: sum(c * c for c in q) > 0.05)
    return cls(
        **draw(_shape(cls)),
        op=draw(st.sampled_from(OPERATIONS)),
        blend=draw(st.one_of(st.just(0.0), st.floats(0.02, 0.3))),
        translation=draw(st.tuples(*[st.floats(-0.6, 0.6)] * 3)),
        rotation=draw(quat),
        scale=draw(st.floats(0.5, 2.0)),
        albedo=draw(st.tuples(unit, unit, unit)),
        roughness=draw(unit),
    )


def _world_box(model):
    """Union of the placed local boxes (computed from reference_field.local_box and the reference rotation)."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for e in model:
        a, b = local_box(e)
        corners = np.array([[(a, b)[(i >> k) & 1][k] for k in range(3)] for i in range(8)])
        w = e.scale * corners @ quaternion_matrix(e.rotation).T + np.asarray(e.translation)
        lo, hi = np.minimum(lo, w.min(axis=0)), np.maximum(hi, w.max(axis=0))
    return lo - 0.3, hi + 0.3


def _fold_points(model, seed):
    """2000 points: 1000 uniform in the model's box and the 1000 of 6000 more nearest to the reference surface."""
    rng = np.random.default_rng(seed)
    lo, hi = _world_box(model)
    cand = f32(rng.uniform(lo, hi, (6000, 3)))
    d = reference_fold(model, cand)[0]
    return np.concatenate([f32(rng.uniform(lo, hi, (1000, 3))), cand[np.argsort(np.abs(d))[:1000]]])


def _assert_fold_matches(model, pts):
    d, albedo, rough = field(model, pts)
    rd, ralbedo, rrough, ambiguous = reference_fold(model, pts)
    finite = np.isfinite(rd)
    np.testing.assert_array_equal(np.isfinite(d), finite)  # +inf exactly where nothing was added (or all carved)
    np.testing.assert_allclose(d[finite], rd[finite], atol=2e-6, rtol=2e-6)
    ok = ~ambiguous  # everywhere but hard-step ties (e.g. two identical hard adds tie at every point)
    np.testing.assert_allclose(albedo[ok], ralbedo[ok], atol=2e-4, rtol=0)
    np.testing.assert_allclose(rough[ok], rrough[ok], atol=2e-4, rtol=0)


@settings(max_examples=25, deadline=None)
@given(model=st.lists(edits(), min_size=1, max_size=8), seed=st.integers(0, 2**32 - 1))
def test_fold_matches_reference(model, seed):
    """The Dr.Jit fold equals the float64 reference fold (transform, primitive distance, smin/smax, blend
    weights, material lerps) on random models of 1-8 edits of every primitive and operation, soft and hard.

    Distances to float32 tolerance (2e-6 abs + rel) everywhere; albedo and roughness to 2e-4 where defined: points
    within 1e-4 of a hard (r = 0) step flip are excluded, since there float32 may take the other side.
    """
    _assert_fold_matches(model, _fold_points(model, seed))


@pytest.mark.parametrize("case", list(ALL_CASES))
def test_placed_primitive_matches_reference(case):
    """Every primitive case, rotated, scaled by 1.7 and translated, equals the reference ``s·d(R^T(p - t)/s)``
    to float32 tolerance at points near its surface and across its box: the random models above may draw few
    of a given primitive, this pins each one's formula (bounds included: the documented bound is the contract)
    and the placement of the world distance."""
    edit = ALL_CASES[case].model_copy(
        update={"rotation": (0.6, -0.3, 0.7, 0.2), "scale": 1.7, "translation": (0.3, -0.2, 0.5)}
    )
    rng = np.random.default_rng(sum(map(ord, case)) + 11)
    q, _ = brute_queries(case)
    local = np.concatenate([q, rng.uniform(*local_box(edit, pad=0.3), (600, 3))])
    world = f32(1.7 * local @ quaternion_matrix(edit.rotation).T + np.asarray(edit.translation))
    np.testing.assert_allclose(field([edit], world)[0], reference_fold([edit], world)[0], atol=2e-6, rtol=2e-6)


# --------------------------------------------------------------------------------------------------------------
# what paint, subtract and far adds may touch
# --------------------------------------------------------------------------------------------------------------

BASE_MODEL = [
    Ellipsoid(radii=(0.5, 0.4, 0.45), albedo=(0.9, 0.1, 0.1), roughness=0.2),
    Cuboid(
        half_extents=(0.3, 0.3, 0.3),
        rounding=0.05,
        translation=(0.45, 0.0, 0.0),
        blend=0.15,
        rotation=(0.9, 0.3, 0.1, 0.0),
        albedo=(0.1, 0.9, 0.1),
        roughness=0.7,
    ),
    Torus(
        major_radius=0.3,
        minor_radius=0.08,
        translation=(-0.3, 0.25, 0.0),
        blend=0.05,
        albedo=(0.1, 0.1, 0.9),
        roughness=0.4,
    ),
]


def _points(n=6000, seed=0):
    return f32(np.random.default_rng(seed).uniform(-1.2, 1.2, (n, 3)))


def _own_distance(edit, pts):
    """The edit's world distance as the fold sees it: a lone add gives acc = smin(+inf, d, r) = d bit for bit."""
    return field([edit.model_copy(update={"op": "add"})], pts)[0]


@pytest.mark.parametrize("blend", [0.0, 0.2])
@pytest.mark.parametrize("position", [1, 3])
def test_paint_recolours_only_its_soft_coverage(blend, position):
    """A paint never changes the distance (bit for bit) and leaves albedo/roughness bit-identical wherever its
    own distance is ≥ r (its coverage ``clamp(0.5 - 0.5 d/r, 0, 1)`` is 0); appended last, inside d ≤ -r it
    sets the paint colour and in the band it is exactly the lerp by that coverage. It must recolour somewhere."""
    paint = Cylinder(
        radius=0.3,
        half_height=0.6,
        rounding=0.05,
        op="paint",
        blend=blend,
        translation=(0.1, 0.1, 0.1),
        rotation=(0.8, 0.0, 0.6, 0.0),
        albedo=(0.9, 0.9, 0.0),
        roughness=0.95,
    )
    pts = _points()
    d0, a0, r0 = field(BASE_MODEL, pts)
    d1, a1, r1 = field([*BASE_MODEL[:position], paint, *BASE_MODEL[position:]], pts)
    dp = _own_distance(paint, pts)
    np.testing.assert_array_equal(d1, d0)
    outside = dp >= blend + (1e-4 if blend == 0 else 0.0)
    assert outside.sum() > 1000
    np.testing.assert_array_equal(a1[outside], a0[outside])
    np.testing.assert_array_equal(r1[outside], r0[outside])
    assert (np.abs(a1 - a0).max(axis=1) > 1e-3).sum() > 100
    if position == len(BASE_MODEL):
        w = np.ones_like(dp) if blend == 0 else np.clip(0.5 - 0.5 * dp / blend, 0.0, 1.0)
        w = np.where(dp >= blend, 0.0, w)
        covered = dp < -1e-4 if blend == 0 else np.ones(len(dp), bool)
        expect = a0 + (np.asarray(paint.albedo) - a0) * w[:, None]
        np.testing.assert_allclose(a1[covered], expect[covered], atol=1e-5, rtol=0)
        np.testing.assert_allclose(r1[covered], (r0 + (paint.roughness - r0) * w)[covered], atol=1e-5, rtol=0)
        if blend > 0:
            assert ((w > 0.05) & (w < 0.95)).sum() > 50  # the soft band was exercised


@pytest.mark.parametrize("blend", [0.0, 0.1])
def test_subtract_never_recolours(blend):
    """A subtract (appended, or followed by a paint whose weight ignores acc) leaves albedo and roughness
    bit-identical everywhere, while it does carve: the distance grows at many points and never shrinks."""
    carve = Cuboid(
        half_extents=(0.25, 0.6, 0.25),
        op="subtract",
        blend=blend,
        translation=(0.2, 0.0, 0.1),
        rotation=(0.9, 0.0, 0.4, 0.1),
        albedo=(0.0, 1.0, 1.0),
        roughness=0.0,
    )
    paint = Biscuit(radius=0.6, half_thickness=0.1, op="paint", blend=0.1, albedo=(1.0, 1.0, 1.0))
    pts = _points(seed=1)
    for tail in ([], [paint]):
        d0, a0, r0 = field([*BASE_MODEL, *tail], pts)
        d1, a1, r1 = field([*BASE_MODEL, carve, *tail], pts)
        np.testing.assert_array_equal(a1, a0)
        np.testing.assert_array_equal(r1, r0)
        assert (d1 - d0).min() >= -1e-6
        assert (d1 - d0 > 1e-3).sum() > 100


@pytest.mark.parametrize("blend", [0.0, 0.2])
@pytest.mark.parametrize("position", [1, 3])
def test_far_add_changes_nothing(blend, position):
    """Where an add's own distance is ≥ acc + r (acc: the field before it), smin returns acc and the weight is
    0, so distance, albedo and roughness stay bit-identical; nearer (d < acc - r) the add must show."""
    extra = Markoid(
        radii=(0.3, 0.2, 0.25),
        powers=(3.0, 6.0, 2.5),
        translation=(1.0, 0.8, 0.0),
        blend=blend,
        rotation=(0.7, 0.7, 0.1, 0.0),
        albedo=(1.0, 0.5, 0.0),
        roughness=1.0,
    )
    pts = _points(seed=2)
    acc = field(BASE_MODEL[:position], pts)[0]
    d0, a0, r0 = field(BASE_MODEL, pts)
    d1, a1, r1 = field([*BASE_MODEL[:position], extra, *BASE_MODEL[position:]], pts)
    de = _own_distance(extra, pts)
    far = de >= acc + blend
    assert far.sum() > 300
    np.testing.assert_array_equal(d1[far], d0[far])
    np.testing.assert_array_equal(a1[far], a0[far])
    np.testing.assert_array_equal(r1[far], r0[far])
    near = de < acc - blend - 1e-3
    assert near.sum() > 50 and (np.abs(a1 - a0).max(axis=1)[near] > 1e-3).mean() > 0.5

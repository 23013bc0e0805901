"""A model's bounds contain its surface: checked with the independent reference field, off the evaluator's grid."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from reference_field import reference_fold
from strategies import models

from offline.mesh import surface_nets, unmatched_edges
from shared_scene.bounds import surface_margins
from shared_scene.field import EditTable, evaluate
from shared_scene.primitives import Cuboid, Ellipsoid, Markoid, Stroke, world_bounds
from shared_scene.scene import Model

# A hard slab, then a soft ball whose blend (1.0) reaches the slab's side faces: smin pushes them out by ~r/4 there.
PUSHED = Model(
    name="pushed",
    edits=(
        Cuboid(half_extents=(1.0, 0.5, 1.0), translation=(0.0, -0.5, 0.0)),
        Ellipsoid(radii=(0.1,) * 3, translation=(0.5, 0.35, 0.0), blend=1.0),
    ),
    resolution=256,
)


def face_points(lo: np.ndarray, hi: np.ndarray, n: int = 24) -> np.ndarray:
    """An n × n lattice on each of the six faces of the box [lo, hi]."""
    u = np.linspace(0.0, 1.0, n)
    out = []
    for axis in range(3):
        a, b = [i for i in range(3) if i != axis]
        grid = np.stack(np.meshgrid(u, u, indexing="ij"), -1).reshape(-1, 2)
        for side in (lo[axis], hi[axis]):
            p = np.empty((len(grid), 3))
            p[:, axis] = side
            p[:, a] = lo[a] + grid[:, 0] * (hi[a] - lo[a])
            p[:, b] = lo[b] + grid[:, 1] * (hi[b] - lo[b])
            out.append(p)
    return np.concatenate(out)


def test_a_soft_add_pushing_out_a_hard_face_stays_inside_the_bounds():
    lo, hi = PUSHED.bounds()
    x = np.linspace(1.0, 1.2, 201)
    line = np.stack([x, np.full_like(x, -0.05), np.zeros_like(x)], -1)
    inside = reference_fold(PUSHED.edits, line)[0] < 0
    reach = x[inside].max()
    assert reach > 1.03  # the soft add does push the slab's face out: the case the old padding missed
    assert hi[0] > reach and PUSHED.extent()[1][0] < reach
    table = EditTable.of(PUSHED.edits)
    field, _ = evaluate(PUSHED, 128, table=table)
    assert unmatched_edges(surface_nets(field, table).faces) == 0  # the mesh is closed: nothing clipped


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(models(max_edits=8))
def test_the_field_is_positive_just_outside_every_face_of_the_bounds(model):
    lo, hi = model.bounds()
    eps = 1e-6 * float(np.max(hi - lo))  # a hard face may lie on the box: the surface is in the closed box
    d = reference_fold(model.edits, face_points(lo - eps, hi + eps))[0]
    assert np.all(d > 0), f"surface reaches the bounds' faces: min f = {d.min():.3g}"
    elo, ehi = model.extent()
    assert np.all(lo <= elo + 1e-12) and np.all(hi >= ehi - 1e-12)


def test_bound_primitives_need_their_floor():
    """An elongated ellipsoid's bound is far below its distance off its long end, and a blend there reaches
    further than the distance to its box suggests: the margin grows by max / min radii."""
    long = Ellipsoid(radii=(1.0, 0.05, 0.05), blend=0.2)
    ball = Ellipsoid(radii=(0.05,) * 3, blend=0.2)
    assert margins([long]).min() > 10 * margins([ball]).max()
    assert not margins([Cuboid(), Stroke()]).any()  # hard adds only: the hull itself
    markoid = Markoid(radii=(0.3, 0.2, 0.1), powers=(2.0, 8.0, 16.0), blend=0.1)
    assert markoid.distance_floor(margins([markoid]).min()) > 0.25 * 0.1  # a lone soft add: its own bulge, r/4
    inner = Ellipsoid(radii=(1.0, 0.05, 0.05), blend=0.2)  # deep inside a big hard box: no face is near it
    assert margins([Cuboid(half_extents=(3.0, 3.0, 3.0)), inner]).max() < margins([long]).min()


def margins(adds):
    return surface_margins(adds, *world_bounds(adds))

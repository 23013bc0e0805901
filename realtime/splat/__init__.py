"""The compute splatter: point clusters → a 64-bit depth|id buffer → a gbuffer, one call per frame.

Per frame, for every (instance, group) pair of every LOD level, then for the clusters of the groups that pass:

- Cull by the view frustum (the cluster's bounding sphere, grown by the splat footprint and the largest circle of
  confusion over its depth range) and by its normal cone: with axis ``a``, half-angle α (``cos α > 0``) and sphere
  (c, r), every point faces away from every lens point when ``dot(c - e, a) - r' > sin α (|c - e| + r')``,
  ``r' = r + aperture``.
- Pick the level. At view depth z a level-0 voxel covers ``s₀ = v₀ · scale · f_px / z`` pixels; the continuous level
  ``λ = log2(spacing / s₀) + lod_bias`` puts ``spacing`` pixels between voxels. A point of level l is drawn where
  ``clamp(floor(λ), 0, L - 1) = l`` at its own depth, so each place is drawn by one level; a cluster is kept when
  its sphere's λ range reaches that level.
- Drop points facing away: ``dot(n, x - e) > 0.05 |x - e| + A`` (A the lens radius: some lens point may still see
  them).
- Russian roulette: a level-l point is kept at rate ``r = clamp(keep · (s_l / spacing)², ¼, 1)``, so the kept
  splats average one per ``spacing²`` pixels of surface facing the camera and the density is continuous across
  level changes. The choice is a window of the cluster's points, which are stored in bit-reversed order along
  its Hilbert run (:mod:`realtime.points`): the window starts at ``u · count`` on the circle of ranks, u uniform
  per (seed, frame, instance, cluster), and a point ``d`` ranks into it is kept when ``d < r · count``
  (:func:`.kernel.keep_window`). Each point is kept with probability r, kept points are spread evenly over the
  cluster rather than clumped, and the kernel visits only the ``⌈r_max · count⌉`` ranks that the cluster's
  largest rate (at its nearest depth) can keep.
- Splat: the point moves by the frame's sub-pixel jitter (:func:`realtime.sampling.frame_jitter`) and, for a thin
  lens of radius A focused at F, by ``A (1 - F / z) f_px / F`` times a uniform lens-disc sample; it then writes
  ``(float bits of z) << 32 | slot`` with ``scatter_reduce(Min)`` into the ``side × side`` pixels whose centres lie
  within ``side / 2`` of it, ``side = clamp(ceil(footprint · s_l / spacing), footprint, 16)``: the footprint, grown
  where the finest level's voxels cover more than ``spacing`` pixels (closer than the model's resolution supports),
  so close-ups stay closed. Positive floats order as their bits, so the nearest splat wins.
- Shadow casters (``caster``: the camera is a light's, the frame a shadow map): a square splat centred on a point
  of a silhouette overhangs it by its support along the silhouette's outward direction, ``(side / 2)(|m_x| +
  |m_y|)`` pixels, m the normal's components across the view. So each point is first moved against its normal n
  by ``(side / 2)(|n·r| + |n·u|)`` pixel widths at its depth (r, u the view's axes): at a silhouette, where n lies
  across the view, that cancels the overhang, and a point facing the light (n along the view) stays where it is. A
  map's shadows then keep their casters' area rather than growing by half a splat around every silhouette. The
  resolve holds a caster's depth no nearer than its point's: a silhouette point's tangent plane reaches the texels
  it now covers only at grazing incidence, far in front of the surface there.
- Gap fill (``fill_gaps``): an empty pixel between two covered neighbours on opposite sides (left-right, up-down,
  or a diagonal pair) whose depths differ by less than :data:`GAP_DEPTH_PIXELS` pixel widths at that depth takes
  the nearer one's key: the stochastic keep leaves such one-pixel gaps on surfaces now and then, and TAA would
  otherwise have to hide them. Gaps between separate surfaces (a depth step) stay open.
- Resolve: each pixel's winning slot gives back (instance, cluster, point); the gbuffer holds its world normal,
  albedo, roughness, instance and point id, coverage, and the view depth where the pixel's ray (through its sample
  position: the pixel centre less the frame jitter) meets the point's tangent plane, clamped to the point's depth ±
  8 × the splat's side in pixel widths (a splat is a small disc facing along its normal, not a camera-facing
  square; the clamp only stops rays that graze the plane).

Slots: the i-th visible (instance, cluster) pair owns the :data:`CLUSTER_SIZE` slots from ``256 i``, one per point
position in the cluster; a splat's key carries its slot, from which the resolve recovers what it drew.

Modules: :mod:`.scene` (the packed clouds and the instance poses), :mod:`.view` (the camera as the kernels see
it), :mod:`.cull`, :mod:`.kernel` (splat and gap fill), :mod:`.resolve` and :mod:`.splatter` (the frame's driver).
"""

from .scene import SplatScene
from .splatter import splat

__all__ = ["SplatScene", "splat"]

"""The brick engine (the seed's "engine 2"): the evaluator's field as bricks in an atlas, a LOD cut of constant
screen size, and per pixel of each brick's cube a march to the zero crossing, written with the splatter's 64-bit
atomic min into the same kind of buffer and resolved to the same gbuffer.

- Bricks (:mod:`.atlas`): a brick is one leaf block of the sparse field that the surface crosses, 4³ voxels and
  5³ samples with the one-sample apron, distances in 8 bits over ±2 voxels (at most 0.008 voxels of surface
  error) and the field's material word per sample: 625 bytes a brick. An 8³-voxel brick would need samples of the
  blocks the evaluator proved far from the surface, which it does not keep; one block is the evaluator's own unit.
  Each LOD level's field (:mod:`realtime.lod`) gives its level's bricks.
- The cut: at view depth z a level-l brick covers about ``s_l = 4 · 2^l v₀ · scale · f_px / z`` pixels; the level
  drawn at z is the one whose bricks cover between ``brick_pixels`` and twice that (less ``lod_bias``), so level l
  is drawn over ``z ∈ [u 2^l, u 2^(l+1))``, ``u = 4 v₀ scale f_px / brick_pixels · 2^(-lod_bias)``, the first level
  from 0 and the last to ∞. A brick is kept when its depth range meets its level's, grown by 1 % so that two
  levels overlap where they meet (the nearer hit wins there) rather than leave a crack, and its hits are kept only
  in that range.
- The cull: a brick is drawn when its box (the bounds of its voxels the surface crosses) lies in front of the near
  plane, when its screen rectangle (the pixels whose samples fall within the box's projected bounds, grown by the
  lens's largest circle of confusion over its depths) meets the frame, and when its gradient cone does not face
  away from every lens point (the splatter's test): the cone holds the trilinear gradient anywhere in those voxels
  (:func:`.atlas.surface_bounds`), and the march only draws crossings from outside to inside, where the gradient
  faces the ray, so a brick facing away holds nothing to draw.
- Scatter, then gather (:mod:`.march`): every pixel of a visible brick's rectangle intersects the pixel's camera
  ray (through its sample position, the pixel centre less the frame's jitter; for a thin lens from a lens point,
  a hash of seed, frame and pixel, through the focus) with the brick's box in its model space, and marches the
  trilinear interpolant f of the brick's samples from the entry to the exit in steps of ``max(f / √3, ¼ voxel)``:
  the interpolant of 1-Lipschitz samples is √3-Lipschitz, so only a feature thinner than a quarter voxel along the
  ray can be stepped over. The first step from f ≥ 0 to f < 0 is refined by two regula falsi steps (four moved no
  test's depth by 0.001 voxels and cost a third more of the march), and the hit writes ``(float bits of its view
  depth τ) << 32 | visible brick`` with ``scatter_reduce(Min)``. (Keeping a voxel's corners from step to step,
  gathering them only when the march enters a new voxel, made the march slower here: 140 ms against 105.)
- Resolve (:mod:`.resolve`): the winning brick, the hit at τ on the pixel's ray, the normal ``R ∇f / |∇f|`` of the
  trilinear field there, the trilinear blend of the corner samples' albedo and roughness; the brick's index is the
  gbuffer's ``point`` id.

The shadow maps, the ISMs and the AO's voxel cascades keep reading the point clouds: only the main view's gbuffer
comes from the bricks (``FrameSettings.geometry``).
"""

from .atlas import BrickLevel, BrickScene, build_bricks

__all__ = ["BrickLevel", "BrickScene", "build_bricks"]  # the frame's entry point: .engine.draw_bricks

"""The loose splatter (the seed's megasplats): each seed of a loose model (:mod:`shared_scene.splat_seeds`) is a
textured square splat, blasted to the screen as a mini point cloud with the splatter's 64-bit atomic min.

- Seeds in view (:func:`.kernel.visible_seeds`): the splat's bounding sphere in front of the near plane and in the
  frustum (grown by the lens's circle of confusion).
- The mini cloud's size: a splat of side s metres at depth z covers ``P = s f_px / z`` pixels a side; it draws the
  brush's cloud of ``k = 2^⌈log2 √2 P⌉`` samples a side (:mod:`.brush`; 1 ≤ k ≤ 64), so its samples are at most
  1/√2 pixel apart and every pixel it covers holds one however it turns: no holes, from one pixel far away to
  thousands of samples close up; beyond 64 samples a side each sample grows to a square of ``⌈√2 P / 64⌉``
  pixels.
- Orientation: the splat's axes lie in the tangent plane of the seed's normal (``orient = surface``) or in the
  camera's view plane (``camera``), turned by the seed's angle.
- Stochastic transparency: sample j of seed i, landing in pixel p, is kept when ``u(seed, frame, i, p) < α_j``, its
  cell's mean alpha: one uniform number per (seed, pixel), shared by the seed's samples there, so the seed covers
  p with probability ``max_j α_j`` over them, whatever their number (1 to 4 as the splat turns); the reference
  covers it with the mean alpha over the pixel (the fraction of its rays the mask stops). Smooth brushes differ by
  the alpha's change across a pixel (+3.6 % over the inside of a 40-pixel soft disc); a pixel the splat's edge
  crosses is covered as if the splat filled it. An independent number per sample instead covered a pixel of n
  samples with ``1 − Π (1 − α_j)``, too much, and one scaled to ``1 − (1 − α)^(1/m)`` for the mean count m still
  7 % too little (n varies about m, and the coverage is concave in n). TAA averages the coverage over frames.
- Keys: ``(float bits of depth) << 32 | LOOSE | pair`` (:data:`.kernel.LOOSE`, the slot's top bit; pair the seen
  (instance, seed)); the resolve (:func:`realtime.splat.resolve.winners`) gives the pixel the seed's normal,
  albedo and roughness at the sample's depth, and ``point = LOOSE | seed``.

The tight clusters of a loose model are not drawn in the camera's view, but its shadow maps (cascades, ISMs) and the
AO's voxel cascades still read them: the loose look is the camera's, the light sees the surface.
"""

"""Built-in scenes: deterministic procedural sculptures for tests, benchmarks and the demo.

Every sculpture is an ordered edit list produced from fixed seeds (``numpy.random.default_rng``), so a build
gives the same bits every call. The generators are split into one small function per sculpture part; each
returns a list of edits that the model builder concatenates in fold order (adds, then carving subtracts, then
details and paint).

Built-ins (``names()``):
  tiny       a dozen-edit critter: soft-blended ellipsoids, a stroke tail, a carved mouth, painted belly and eyes.
  head_1k    a lion head of ~1,000 edits: blended skull, carved eyes/nostrils/mouth, fangs, a mane of strokes.
  mech_10k   a hard-surface bipedal mech of ~10,000 edits: panels, grooves, vents, rivets, weapons, paint.
  head_50k   the same lion refined to ~50,000 edits: fine mane strands, fur tufts, paint dabs.
  instances  critters, rocks and a ground slab as instances, some moving.
  default    the demo: the lion bust on a pedestal over a ground slab; sun, spot, gradient sky, light fog.
  seq_*      small sequences over time (:mod:`.sequences`): static, a camera orbit, a disocclusion, the lion
             opening its mouth.

Units are metres, y is up, sculptures face +z. Models above ~256 edits name a ``.npz`` sidecar
(``edits_file``) so that saving writes their edits beside the scene file.
"""

from .scenes import BUILTINS, Builtin, get, names
from .shapes import SIDECAR_THRESHOLD

__all__ = ["BUILTINS", "SIDECAR_THRESHOLD", "Builtin", "get", "names"]

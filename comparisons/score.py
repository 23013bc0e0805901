"""``score(frames, reference, settings) -> Scores``: realtime runs against a ground-truth reference set.

Inputs are values: :class:`realtime.Frames` and :class:`offline.ReferenceSet` of the same scene and camera, rendered
here or read back from the folders ``claybench frame`` and ``claybench gt`` write (:mod:`realtime.io`,
:mod:`offline.io`); both are scored through the planes their EXR files hold, so a score from memory equals the score of
the same frames read back. Scored: the gbuffer against the reference AOVs (:mod:`comparisons.geometry`), the albedo
image with the image metrics (:mod:`comparisons.metrics`) over the pixels both cover, and, when the frame carries
light (``FrameSettings.lighting``), its radiance and each light layer against the reference stage of that name
(:mod:`comparisons.radiance`), the radiance against the modelled reference too (:mod:`comparisons.modelled`), each
with its verdict (:mod:`comparisons.verdict`). The note says what the frame still lacks.

``scores.json`` (format ``claybench-scores``, version 1), a stable schema:

- ``realtime``: the frame.json document without its wall times (``timing_ms``: no seed fixes them); ``reference``:
  the reference.json document;
- ``lighting``: whether the realtime frame carries radiance, with ``note`` saying what is and is not in it;
- ``radiance``: with lighting, {stage: scores} of :mod:`comparisons.radiance` (``radiance`` against the full
  reference, ``direct.light_<i>``, ``direct.environment``, ``fog``, ``indirect``, each against its stage): ``pixels``,
  ``mse``, ``rel_mse`` with ``rel_mse_epsilon``, ``smape`` with ``smape_epsilon``, ``psnr``, ``flip_ldr``,
  ``delta_e2000``, ``flip_hdr``, ``mean`` and ``reference_mean`` (per channel) of run 0; with ≥ 2 runs
  ``decomposition`` (:class:`Decomposition`.as_dict); and ``verdict``;
- ``modelled``: with lighting, the radiance against the modelled reference (:mod:`comparisons.modelled`): ``stages``
  (the reference stages it sums: the frame's light layers the reference has), ``unmatched`` (the frame's light
  layers the reference has no stage of, not summed), ``unmodelled_share`` (the full reference less the modelled one,
  over the pixels both cover and the channels, in % of the full one's mean) and ``radiance`` (the scores of a stage,
  as above, against it); {} when the frame has no light layer the reference has;
- ``verdict`` of every stage (:mod:`comparisons.verdict`): ``within_noise`` (bool) and ``passing_fraction`` (of the
  ``tests`` per-pixel, per-channel t-tests that pass), ``alpha`` (the family-wise level, 0.01), ``threshold`` (the
  Šidák per-test level α'), ``required`` (0.9975), ``runs``, ``reference_seeds`` and ``distribution``; with fewer
  than 2 runs ``within_noise`` and ``passing_fraction`` are null and ``reason`` says why;
- ``ao``: with lighting, the scores of :mod:`comparisons.ao` (the AO plane against the reference's, with its
  ``verdict``), or ``{"skipped": why}`` when the AO distances differ;
- ``shadows``: {``light_<i>``: scores} of :mod:`comparisons.shadows`, the maps against exact visibility, when the
  comparison was given the scene (``score_scene`` and ``demo``; not ``compare`` of two folders); else empty;
- ``geometry``: ``runs``; ``per_run`` and ``mean``, each with ``holes`` and ``extra`` (fractions), ``depth_voxels``,
  ``normal_degrees``, ``albedo_abs`` and ``albedo_delta_e2000`` (each ``mean``, ``median``, ``p95``, ``p99``, ``max``,
  ``count``, of absolute values), ``depth_signed_mean_voxels``; with ≥ 2 runs ``decomposition`` of ``coverage``,
  ``depth`` (metres²) and ``albedo``, each as :class:`Decomposition`.as_dict;
- ``albedo_image``: ``mse``, ``rel_mse`` with ``rel_mse_epsilon``, ``smape`` with ``smape_epsilon``, ``psnr``,
  ``flip_ldr``, ``delta_e2000``, over ``pixels`` pixels (run 0, sRGB display values for PSNR, FLIP and ΔE);
- ``crop``: ``[y0, y1, x0, x1]`` when the scores cover a crop, else null;
- then the sections a layer above adds (:class:`comparisons.io.Appendix`), each under its own key.

Outputs (:mod:`comparisons.io`): ``scores.json``, ``report.html``, the heatmaps ``error_depth.png``,
``error_normal.png``, ``error_albedo.png`` and ``error_coverage.png``, and ``errors.exr`` (run 0: ``depth_voxels``,
``normal_degrees``, ``albedo_abs``, ``albedo_delta_e2000``, ``coverage`` = -1 hole / +1 extra; with ≥ 2 runs
``albedo.bias.R`` …, ``albedo.noise.R`` …, ``coverage.bias``, ``coverage.noise``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from offline.io import FORMAT as REFERENCE_FORMAT
from offline.io import META as REFERENCE_META
from offline.reference import ReferenceSet
from realtime.frames import Frames
from realtime.io import FORMAT as FRAME_FORMAT
from realtime.io import META as FRAME_META
from shared_scene.errors import ClaybenchError
from shared_scene.files import document
from shared_scene.identity import differences
from shared_scene.layers import AO, INDIRECT
from shared_scene.settings import Settings

from . import metrics
from .ao import ao_mismatch, score_ao
from .geometry import both_covered, decompositions, error_maps, score_geometry, vec
from .radiance import score_modelled, score_radiance

FORMAT = "claybench-scores"
NOTE = (
    "The realtime frame has no lighting yet: this report scores what exists, the gbuffer (coverage, depth, normals, "
    "albedo) against the ground truth's AOVs, and the albedo image with the image metrics."
)
LIT_NOTE = (
    "The realtime frame carries direct light from every light, each shadowed by its shadow maps (sun cascades, "
    "imperfect shadow maps for spots and point lights); the environment's light (stochastic AO rays through the "
    "z-buffer and voxel cascades for the diffuse sky, a prefiltered split sum for the specular); the fog's single "
    "scattering of every light and of the sky; and {bounce} The radiance score against the full reference counts "
    "what the frame leaves out (the reference path-traces every bounce, in the fog too) as bias; against the modelled "
    "reference (the sum of the reference stages the frame carries) it does not, and the unmodelled share names it. "
    "The per-stage scores isolate each approximation. Scored over the pixels both images cover; the gbuffer against "
    "the AOVs too."
)
BOUNCE_NOTE = {
    True: "one interreflection, gathered from radiance cascades along the AO rays (the indirect stage).",
    False: "no light reflected between surfaces (the bounce is off).",
}

Crop = tuple[int, int, int, int]  # y0, y1, x0, x1


@dataclass(frozen=True)
class ScoreSettings(Settings):
    crop: Crop | None = None  # score only the pixels [y0, y1) × [x0, x1)

    def __post_init__(self):
        if self.crop is not None and (len(self.crop) != 4 or not all(isinstance(v, int) for v in self.crop)):
            raise ClaybenchError(f"crop: {self.crop!r} is not four integers y0,y1,x0,x1")


@dataclass(frozen=True)
class Scores:
    """The scores of one comparison (module docstring) and the per-pixel images they came from (``images``: run 0's
    and the reference's planes, run 0's error maps and, with ≥ 2 runs, the decompositions)."""

    realtime: dict  # the frame.json document
    reference: dict  # the reference.json document
    geometry: dict
    albedo_image: dict
    crop: Crop | None
    images: dict = field(repr=False)
    radiance: dict = field(default_factory=dict)  # comparisons.radiance, when the frame carries light layers
    ao: dict = field(default_factory=dict)  # comparisons.ao, when the frame carries an AO plane
    shadows: dict = field(default_factory=dict)  # comparisons.shadows, when the scene was given and maps were used
    modelled: dict = field(default_factory=dict)  # comparisons.radiance.score_modelled, when the frame carries light
    note: str = NOTE

    @property
    def lighting(self) -> bool:
        return bool(self.radiance)

    def to_json(self) -> dict:
        """The ``scores.json`` document: plain JSON values, inf and NaN as null."""
        doc = {
            "format": FORMAT,
            "version": 1,
            "realtime": self.realtime,
            "reference": self.reference,
            "lighting": self.lighting,
            "note": self.note,
            "geometry": self.geometry,
            "albedo_image": self.albedo_image,
            "radiance": self.radiance,
            "modelled": self.modelled,
            "ao": self.ao,
            "shadows": self.shadows,
            "crop": list(self.crop) if self.crop is not None else None,
        }
        return json_values(doc)


def albedo_image_scores(run: dict, reference: dict) -> dict:
    """Image metrics of run 0's albedo against the reference's, over the pixels both cover."""
    mask = both_covered(run, reference)
    return metrics.image_metrics(vec(run, "albedo", "RGB"), vec(reference, "albedo", "RGB"), mask)


def check_same_render(frames: Frames, reference: ReferenceSet) -> None:
    """Refuse to compare renderings of different things (:mod:`shared_scene.identity`), naming both and what
    differs."""
    if list(frames.meta.get("resolution", [])) != list(reference.resolution):
        raise ClaybenchError(
            f"{frames.source}/{FRAME_META}: resolution: {frames.meta.get('resolution')} differs from "
            f"{reference.source}/{REFERENCE_META}'s {list(reference.resolution)}; render both from the same camera"
        )
    for what, found, name in (
        (frames, frames.meta.get("identity"), FRAME_META),
        (reference, reference.identity, REFERENCE_META),
    ):
        if not isinstance(found, dict) or set(found) != {"scene", "camera", "time", "moving"}:
            raise ClaybenchError(
                f"{what.source}/{name}: identity: missing or malformed (written before claybench recorded what it "
                "rendered?); render it again"
            )
    diffs = differences(frames.meta["identity"], reference.identity)
    if diffs:
        raise ClaybenchError(
            f"{frames.source} and {reference.source} render {'; '.join(diffs)}: they cannot be compared"
        )


def check_crop(crop: Crop | None, shape: tuple[int, int]) -> None:
    h, w = shape
    if crop is not None:
        y0, y1, x0, x1 = crop
        if not (0 <= y0 < y1 <= h and 0 <= x0 < x1 <= w):
            raise ClaybenchError(f"crop: {crop} is not inside the {w}x{h} image (y0 < y1 <= {h}, x0 < x1 <= {w})")


def score(frames: Frames, reference: ReferenceSet, settings: ScoreSettings = ScoreSettings()) -> Scores:
    """The :class:`Scores` of ``frames`` against ``reference`` (module docstring), over ``settings.crop``."""
    check_same_render(frames, reference)
    box = settings.crop
    ref = reference.channels()
    check_crop(box, ref["coverage"].shape)
    runs = [{k: metrics.crop(v, box) for k, v in r.items()} for r in frames.channels()]
    ref = {k: metrics.crop(v, box) for k, v in ref.items()}
    voxel = frames.meta["instance_voxel"]
    geometry = score_geometry(runs, ref, voxel)
    images = {"run": runs[0], "reference": ref, "errors": error_maps(runs[0], ref, voxel)}
    if len(runs) >= 2:
        parts = decompositions(runs, ref)
        geometry["decomposition"] = {k: d.as_dict() for k, d in parts.items()}
        images["decomposition"] = parts
    maps: dict = {}
    seeds = reference.settings.seeds
    radiance = score_radiance(runs, ref, seeds, maps)
    skipped = ao_mismatch(frames.meta, reference.meta())
    ao = {"skipped": skipped} if skipped and AO in runs[0] else score_ao(runs, ref, seeds, maps)
    images["stages"] = maps
    return Scores(
        realtime=document(FRAME_FORMAT, {k: v for k, v in frames.meta.items() if k != "timing_ms"}),
        reference=document(REFERENCE_FORMAT, reference.meta()),
        geometry=geometry,
        albedo_image=albedo_image_scores(runs[0], ref),
        crop=box,
        images=images,
        radiance=radiance,
        modelled=score_modelled(runs, ref, seeds) if radiance else {},
        ao=ao,
        note=LIT_NOTE.format(bounce=BOUNCE_NOTE[INDIRECT in runs[0]]) if radiance else NOTE,
    )


def json_values(value):
    """``value`` as plain JSON values, recursively: numpy scalars and tuples as Python's, inf and NaN as null."""
    return _finite(_plain(value))


def _plain(value):
    """numpy scalars and tuples as plain JSON values, recursively."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _finite(value):
    """JSON has no inf or NaN: they become null (documented in the schema as 'none')."""
    if isinstance(value, float) and not np.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value

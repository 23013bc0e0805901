"""Scores over time of a realtime sequence (TAA): convergence to a floor, flicker, ghosting, trails and blur.

A sequence is K independent runs (seeds) × F frames of linear-RGB images, ``runs`` (K, F, H, W, 3); its ground truth
is one reference per frame, ``reference`` (F, H, W, 3), optionally with the per-pixel variance of that reference's
mean, σ_R² (F, H, W, 3), as :mod:`comparisons.decompose` takes it. Functions that do not need several runs also take
one run (F, H, W, 3). ``coverage`` (K, F, H, W) or (F, H, W), where given, selects the counted pixels: those every run
covers in that frame (and, for flicker, in the frame before too). "Mean over pixels" is over the counted pixels and
the three channels; a frame with no counted pixel scores NaN. Every curve is an array over the frames (F,), flicker's
over the F - 1 frame pairs. Given the modelled reference of every frame (:mod:`comparisons.modelled`: the sum of the
reference stages the frames carry), the convergence curves are measured against it too, with the share of each
frame's reference it leaves out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .metrics import REL_MSE_EPSILON
from .modelled import ModelledReference, unmodelled_share

LUMINANCE = np.array([0.2126, 0.7152, 0.0722])  # Rec. 709 / linear sRGB luminance weights
TAIL = 8  # frames whose mean is a curve's floor
NO_DISOCCLUSION = "no disoccluded pixels"  # what the report and the command line say for ghosting then


def _as_runs(images) -> np.ndarray:
    """(K, F, H, W, 3) float64 from runs or from one run (F, H, W, 3)."""
    x = np.asarray(images, dtype=np.float64)
    return x[None] if x.ndim == 4 else x


def _counted(coverage, shape: tuple[int, int, int]) -> np.ndarray:
    """(F, H, W) bool: the pixels every run covers in that frame (all pixels without coverage)."""
    if coverage is None:
        return np.ones(shape, dtype=bool)
    c = np.asarray(coverage, dtype=bool)
    return c.all(0) if c.ndim == 4 else c


def _frame_mean(values: np.ndarray, counted: np.ndarray) -> np.ndarray:
    """(F,): the mean of ``values`` (F, H, W[, 3]) over the counted pixels (and channels) of each frame; NaN for a
    frame with none."""
    v = values.mean(-1) if values.ndim == 4 else values
    n = counted.sum((1, 2))
    total = np.where(counted, v, 0.0).sum((1, 2))
    return np.divide(total, n, out=np.full(n.shape, np.nan), where=n > 0)


def convergence(runs, reference, reference_variance=None, coverage=None) -> dict[str, np.ndarray]:
    """Per frame (F,), for runs X_k (k = 1..K ≥ 2), their mean x̄ and unbiased variance s² across the runs, and the
    reference R with σ_R² (0 when not given), each a mean over pixels:

    - ``bias2 = mean((x̄ - R)² - s²/K - σ_R²)``: unbiased squared bias (the runs' own noise and the reference's
      removed, as :func:`comparisons.decompose.decompose` does; may be slightly negative);
    - ``noise = mean(s²)``;
    - ``mse = mean(Σ_k (X_k - R)² / K - σ_R²)``: a run's MSE against the exact image. Since
      ``Σ_k (X_k - R)² / K = (x̄ - R)² + (K - 1)/K · s²``, ``mse = bias2 + noise`` exactly (tested);
    - ``relmse = mean((Σ_k (X_k - R)² / K - σ_R²) / (R² + ε))``, ε = :data:`comparisons.metrics.REL_MSE_EPSILON`.
    """
    x = _as_runs(runs)
    k = len(x)
    if k < 2:
        raise ValueError("runs: at least 2 independent runs are needed to measure noise")
    ref = np.asarray(reference, dtype=np.float64)
    if x.shape[1:] != ref.shape:
        raise ValueError(f"runs {x.shape[1:]} and reference {ref.shape} differ in shape")
    ref_var = np.zeros_like(ref) if reference_variance is None else np.asarray(reference_variance, dtype=np.float64)
    counted = _counted(coverage, ref.shape[:3])
    variance = x.var(0, ddof=1)
    squared = ((x - ref) ** 2).mean(0) - ref_var
    return {
        "mse": _frame_mean(squared, counted),
        "bias2": _frame_mean((x.mean(0) - ref) ** 2 - variance / k - ref_var, counted),
        "noise": _frame_mean(variance, counted),
        "relmse": _frame_mean(squared / (ref**2 + REL_MSE_EPSILON), counted),
    }


def coverage_convergence(runs, reference, reference_variance=None) -> dict[str, np.ndarray]:
    """:func:`convergence` of the coverage that TAA resolved, ``runs`` (K, F, H, W) in [0, 1], against the
    reference's ``reference`` (F, H, W; the fraction of each pixel's rays that a surface stops) with the variance of
    its mean, over the pixels that either side covers in that frame (the reference or any run): the bias and noise
    of stochastic transparency and of the jittered silhouettes after TAA, frame by frame."""
    x = np.asarray(runs, dtype=np.float64)
    ref = np.asarray(reference, dtype=np.float64)
    counted = (ref > 0) | (x > 0).any(0)
    var = None if reference_variance is None else np.asarray(reference_variance, dtype=np.float64)[..., None]
    return convergence(x[..., None], ref[..., None], var, counted)


def floor_of(curve, tail: int = TAIL) -> float:
    """The floor a converging curve reaches: the mean of its last ``tail`` frames (all of them if fewer). Only a floor
    once the curve has flattened: one still falling over its tail gets a value above where it ends."""
    return float(np.mean(np.asarray(curve, dtype=np.float64)[-tail:]))


def frames_to_floor(curve, floor: float, within: float = 0.1) -> int | None:
    """The first frame index t from which the curve stays at or below ``(1 + within) · floor`` (every frame s ≥ t);
    None if its last frame is above that (a NaN frame counts as above)."""
    above = np.flatnonzero(~(np.asarray(curve, dtype=np.float64) <= (1 + within) * floor))
    if above.size == 0:
        return 0
    return None if above[-1] == len(curve) - 1 else int(above[-1] + 1)


def flicker(images, reference, coverage=None) -> np.ndarray:
    """(F - 1,): ``mean |(I_t - I_{t-1}) - (R_t - R_{t-1})|`` over the pixels counted in both frames, for t = 1..F-1:
    the frame-to-frame change the reference does not have. Per run, then averaged over the runs."""
    x, ref = _as_runs(images), np.asarray(reference, dtype=np.float64)
    change = np.abs(np.diff(x, axis=1) - np.diff(ref, axis=0)).mean(0)
    counted = _counted(coverage, ref.shape[:3])
    return _frame_mean(change, counted[1:] & counted[:-1])


def ghosting(images, reference, mask, coverage=None) -> dict[str, np.ndarray]:
    """The error against the reference inside ``mask`` (K, F, H, W) or (F, H, W), the disoccluded pixels, per frame
    (F,): ``mse = mean((I - R)²)`` and ``mean_abs = mean |I - R|`` over every run's masked (and counted) pixels, NaN
    for a frame where none is; ``pixels``: the masked pixels of a frame, averaged over the runs (the mask's own count
    when one mask is shared)."""
    x, ref = _as_runs(images), np.asarray(reference, dtype=np.float64)
    inside = np.broadcast_to(np.asarray(mask, dtype=bool), x.shape[:4]) & _counted(coverage, ref.shape[:3])
    n = inside.sum((0, 2, 3))
    error = x - ref

    def mean(per_pixel):
        total = np.where(inside, per_pixel.mean(-1), 0.0).sum((0, 2, 3))
        return np.divide(total, n, out=np.full(n.shape, np.nan), where=n > 0)

    return {"mse": mean(error**2), "mean_abs": mean(np.abs(error)), "pixels": n / len(x)}


def trail_error(images, raw_images, reference, coverage=None) -> np.ndarray:
    """(F,): ``mean max(0, |I - R| - |raw - R|)`` of the accumulated images I and the un-accumulated frames ``raw``
    of the same runs: the error the history adds over the frame it was blended with (trails, smears, stale
    colour), 0 where the history only helped. Averaged over the runs."""
    x, raw = _as_runs(images), _as_runs(raw_images)
    ref = np.asarray(reference, dtype=np.float64)
    added = np.maximum(0.0, np.abs(x - ref) - np.abs(raw - ref)).mean(0)
    return _frame_mean(added, _counted(coverage, ref.shape[:3]))


def high_pass(luminance: np.ndarray) -> np.ndarray:
    """``Y - box₃(Y)`` of (F, H, W) luminance: the image less its 3 × 3 box blur (edges replicated)."""
    padded = np.pad(luminance, ((0, 0), (1, 1), (1, 1)), mode="edge")
    h, w = luminance.shape[1:]
    box = sum(padded[:, dy : dy + h, dx : dx + w] for dy in range(3) for dx in range(3)) / 9.0
    return luminance - box


HIGH_PASS_NOISE = 8.0 / 9.0  # Var(Y − box₃(Y)) / Var(Y) for pixel noise independent between pixels: (8/9)² + 8/81


def blur(images, reference, coverage=None, reference_variance=None) -> np.ndarray:
    """(F,): ``1 - E_hf(Ī) / E_hf(R)``, the high-frequency energy lost against the reference, where Ī is the mean
    over the runs, ``E_hf(I) = mean(high_pass(Y(I))²)`` over the counted pixels and ``Y`` the luminance
    (:data:`LUMINANCE`). 0: as sharp as the reference; > 0: blurrier; < 0: noisier or sharper. Noise is not
    detail: the noise each energy holds, :data:`HIGH_PASS_NOISE` × the mean variance of its luminance, is taken
    out, for Ī the variance across the runs / K (with several runs) and for R its ``reference_variance`` (per
    channel, the channels' noise taken as independent), so a noisy reference does not make every rendering look
    blurred. NaN where the reference has no high frequencies."""
    runs, ref = _as_runs(images), np.asarray(reference, dtype=np.float64)
    counted = _counted(coverage, ref.shape[:3])
    mean = runs.mean(0)
    energy = [_frame_mean(high_pass(im @ LUMINANCE) ** 2, counted) for im in (mean, ref)]
    if len(runs) > 1:
        energy[0] = energy[0] - HIGH_PASS_NOISE * _frame_mean((runs @ LUMINANCE).var(0, ddof=1) / len(runs), counted)
    if reference_variance is not None:
        luminance_variance = np.asarray(reference_variance, dtype=np.float64) @ LUMINANCE**2
        energy[1] = energy[1] - HIGH_PASS_NOISE * _frame_mean(luminance_variance, counted)
    return 1.0 - np.divide(energy[0], energy[1], out=np.full(len(ref), np.nan), where=energy[1] > 0)


def _json(values) -> list | None:
    """A curve as a list of floats, NaN and inf as null."""
    if values is None:
        return None
    return [float(v) if np.isfinite(v) else None for v in np.asarray(values, dtype=np.float64)]


def _finite(value: float | None) -> float | None:
    return value if value is None or np.isfinite(value) else None


@dataclass(frozen=True, eq=False)
class TemporalScores:
    """The scores over time of one sequence (module docstring) under the settings named ``label``. Curves are (F,)
    (flicker (F - 1,)); ``ghosting`` (:func:`ghosting`) is None without a disocclusion mask, ``trail`` None without
    the raw frames. The floor is the MSE's (:func:`floor_of` over ``tail`` frames), reached when the MSE stays within
    ``(1 + within)`` of it. Against the modelled reference, when given: ``modelled``, the :func:`convergence` curves
    against it, ``modelled_stages``, the stages it sums, and ``unmodelled`` (F,), the % of each frame's reference it
    leaves out (:func:`comparisons.modelled.unmodelled_share` over the counted pixels). ``coverage``: the
    :func:`coverage_convergence` curves of the coverage TAA resolved, where the sequence kept it."""

    label: str
    runs: int
    within: float
    tail: int
    mse: np.ndarray
    bias2: np.ndarray
    noise: np.ndarray
    relmse: np.ndarray
    flicker: np.ndarray
    blur: np.ndarray
    ghosting: dict[str, np.ndarray] | None = None
    trail: np.ndarray | None = None
    modelled: dict[str, np.ndarray] | None = None
    modelled_stages: tuple[str, ...] = ()
    unmodelled: np.ndarray | None = None
    coverage: dict[str, np.ndarray] | None = None

    @property
    def floor(self) -> float:
        return floor_of(self.mse, self.tail)

    @property
    def frames_to_floor(self) -> int | None:
        return frames_to_floor(self.mse, self.floor, self.within)

    @property
    def mean_ghosting(self) -> float | None:
        """The ghosting MSE over every disoccluded pixel of the sequence: ``Σ_t mse_t · pixels_t / Σ_t pixels_t``;
        NaN when no pixel is disoccluded, None without a mask."""
        if self.ghosting is None:
            return None
        n = self.ghosting["pixels"]
        total = np.where(n > 0, self.ghosting["mse"], 0.0) @ n
        return float(total / n.sum()) if n.sum() > 0 else float("nan")

    @property
    def disoccluded(self) -> bool:
        """Whether any frame has a disoccluded pixel (ghosting is NaN throughout when none has)."""
        return self.ghosting is not None and bool(self.ghosting["pixels"].sum() > 0)

    def summary(self) -> dict:
        """The figures of the report's table: final noise, bias² and MSE (the last frame), the floor and the frames
        to reach it, the mean flicker, ghosting (and the disoccluded pixels per frame it is over) and trail error, and
        the blur of the converged frames (its floor); against the modelled reference (None without it) the final
        bias² and MSE, the MSE floor, and the unmodelled share (mean over the frames, %); of the resolved coverage
        (None without it) the final bias² and noise, its MSE floor and the frames to reach it."""
        m, c = self.modelled, self.coverage
        c_floor = None if c is None else floor_of(c["mse"], self.tail)
        return {
            "final_noise": float(self.noise[-1]),
            "final_bias2": float(self.bias2[-1]),
            "final_mse": float(self.mse[-1]),
            "floor": self.floor,
            "frames_to_floor": self.frames_to_floor,
            "mean_flicker": float(np.mean(self.flicker)) if self.flicker.size else float("nan"),
            "mean_ghosting": self.mean_ghosting,
            "disoccluded_pixels": None if self.ghosting is None else float(np.mean(self.ghosting["pixels"])),
            "mean_trail": None if self.trail is None else float(np.mean(self.trail)),
            "blur": floor_of(self.blur, self.tail),
            "modelled_final_bias2": None if m is None else float(m["bias2"][-1]),
            "modelled_final_mse": None if m is None else float(m["mse"][-1]),
            "modelled_floor": None if m is None else floor_of(m["mse"], self.tail),
            "unmodelled_share": None if m is None else float(np.mean(self.unmodelled)),
            "coverage_final_bias2": None if c is None else float(c["bias2"][-1]),
            "coverage_final_noise": None if c is None else float(c["noise"][-1]),
            "coverage_floor": c_floor,
            "coverage_frames_to_floor": None if c is None else frames_to_floor(c["mse"], c_floor, self.within),
        }

    def to_json(self) -> dict:
        """Plain JSON values: the settings, the summary and every curve as lists; NaN and inf as null."""
        ghost = None if self.ghosting is None else {k: _json(v) for k, v in self.ghosting.items()}
        curves = {name: _json(getattr(self, name)) for name in ("mse", "bias2", "noise", "relmse", "flicker", "blur")}
        summary = {k: _finite(v) if isinstance(v, float) else v for k, v in self.summary().items()}
        modelled = None
        if self.modelled is not None:
            modelled = {
                "stages": list(self.modelled_stages),
                "curves": {name: _json(curve) for name, curve in self.modelled.items()},
                "unmodelled_share": _json(self.unmodelled),
            }
        return {
            "label": self.label,
            "runs": self.runs,
            "frames": len(self.mse),
            "within": self.within,
            "tail": self.tail,
            "rel_mse_epsilon": REL_MSE_EPSILON,
            "summary": summary,
            "curves": {**curves, "ghosting": ghost, "trail": _json(self.trail)},
            "modelled": modelled,
            "coverage": None if self.coverage is None else {name: _json(v) for name, v in self.coverage.items()},
        }


def temporal_scores(
    runs,
    reference,
    mask=None,
    raw=None,
    reference_variance=None,
    within: float = 0.1,
    *,
    label: str = "",
    coverage=None,
    tail: int = TAIL,
    modelled: ModelledReference | None = None,
    resolved_coverage=None,
    reference_coverage=None,
) -> TemporalScores:
    """Every score of a sequence: :func:`convergence`, :func:`flicker`, :func:`blur`, with ``mask`` (the disoccluded
    pixels) :func:`ghosting`, with ``raw`` (the runs' un-accumulated frames) :func:`trail_error`, with the
    ``modelled`` reference of every frame (F, H, W, 3) the convergence against it and the share it leaves out, and
    with the ``resolved_coverage`` of the runs (K, F, H, W) and the ``reference_coverage`` (mean, variance of the
    mean; each (F, H, W)) :func:`coverage_convergence`."""
    curves = convergence(runs, reference, reference_variance, coverage)
    against = {}
    if modelled is not None:
        counted = _counted(coverage, np.shape(reference)[:3])
        against = {
            "modelled": convergence(runs, modelled.mean, modelled.variance, coverage),
            "modelled_stages": modelled.stages,
            "unmodelled": unmodelled_share(reference, modelled.mean, counted),
        }
    return TemporalScores(
        label=label,
        runs=len(runs),
        within=within,
        tail=tail,
        **curves,
        flicker=flicker(runs, reference, coverage),
        blur=blur(runs, reference, coverage, reference_variance),
        ghosting=None if mask is None else ghosting(runs, reference, mask, coverage),
        trail=None if raw is None else trail_error(runs, raw, reference, coverage),
        **against,
        coverage=None
        if resolved_coverage is None or reference_coverage is None
        else coverage_convergence(resolved_coverage, *reference_coverage),
    )

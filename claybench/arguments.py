"""The command line's vocabulary: each option once (flag, type, bounds, help, default), the decorator that gives a
command the options it takes as one :class:`Options`, and the parsers of their text.

A command lists its options by name, in the order its help shows them, each a :class:`Param` (the shared ones here,
:meth:`Param.at` for another default). This module imports nothing that selects a backend: ``claybench --help``
works without one.
"""

from __future__ import annotations

import functools
import inspect
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated

import typer

from shared_scene import ClaybenchError, Scene, builtin, load


@dataclass(frozen=True)
class Param:
    """A command's parameter: its annotated type (``typer.Option`` or ``typer.Argument``) and default."""

    annotation: object
    default: object = inspect.Parameter.empty

    def at(self, default) -> Param:
        """The same parameter with another default."""
        return replace(self, default=default)


def option(kind, default, *flags: str, **info) -> Param:
    """An option of type ``kind``: ``flags`` (default: from its name) and the rest of ``typer.Option``."""
    return Param(Annotated[kind, typer.Option(*flags, **info)], default)


def argument(kind, **info) -> Param:
    return Param(Annotated[kind, typer.Argument(**info)])


FILE = argument(str, help="A scene file, or the name of a built-in scene (see `claybench scenes`).")
JSON = option(bool, False, "--json", help="Print JSON for scripts instead of tables.")
OVERWRITE = option(bool, False, "--overwrite", help="Replace existing output files.")
SCALE = option(float, 1.0, min=0.01, max=4.0, help="Image size as a multiple of the camera's.")
SPP = option(int, 64, min=1, help="Ground truth: samples per pixel of each seed of the radiance.")
ONE_BOUNCE_SPP = option(
    int, 0, min=0,
    help="Ground truth: samples per pixel of each seed of the one-bounce pass (every other stage, AO, the AOVs); "
    "0: chosen by the pilot, each stage's noise floor at most the radiance's.",
)  # fmt: skip
SEEDS = option(int, 4, min=2, help="Ground truth: independent seeds (>= 2), its own variance.")
MESH_FACTOR = option(
    float, 2.0, min=0.125, max=8.0, help="Ground-truth mesh resolution as a multiple of each model's own."
)
SEED = option(int, 0, min=0, help="Seed of the first run; run k uses seed + k.")
CROP = option(str | None, None, help="Score only the pixels of this crop: y0,y1,x0,x1.")
SETTINGS_FILE = option(
    Path | None, None, "--settings", help="A FrameSettings file (recommended.json from `claybench tune`) as the base."
)
SET = option(
    list[str] | None, None, "--set",
    help="A frame setting NAME=VALUE (any FrameSettings field, e.g. ao_rays=4); repeatable.",
)  # fmt: skip
SCHEDULER = option(
    str | None, None, help="A Dask scheduler tcp://HOST:PORT, or 'local' for a LocalCluster on this machine."
)
FRAME_DT = option(float, 1.0 / 30.0, min=1e-6, help="Seconds per frame (FrameSettings.frame_dt).")
LIMITS = {
    "max_hours": option(
        float, 8.0, min=0.0, help="Refuse a ground truth estimated (from a pilot pass) to take longer."
    ),
    "memory_limit": option(float | None, None, min=0.0, help="GiB a job may use (default: the memory available now)."),
}


TRIALS = option(int, 24, min=1, max=100_000, help="Trials to complete (a resumed tune counts its own).")
BUDGET_MS = option(float, ..., min=0.0, help="Frame budget: the recommendation's ms per frame at most.")
SPACE_FILE = option(Path | None, None, "--space", help="A search space, TOML or JSON.")
PROCESSES = option(int, 0, min=0, max=64, help="Local worker processes (0: this process).")
SAMPLER = option(str, "nsga2", help="nsga2, tpe or grid.")
OBJECTIVE = option(
    str, "modelled",
    help="What a tune minimises: the relMSE against the modelled reference (the sum of the reference stages the frame "
    "carries; 'modelled') or against the full one ('radiance').",
)  # fmt: skip
TUNE_FRAMES = option(int, 12, min=2, max=1024, help="Frames of each trial's sequence.")
WARMUP = option(int, 4, min=0, help="Frames before scoring starts.")
SEQUENCE_FRAMES = option(int, 32, min=1, max=4096, help="Frames to render, from frame 0.")
MODES = option(
    str | None, None, help="TAA modes to render and compare, comma-separated (off, clamp, variance, geometric, or all)."
)
REFERENCE = option(bool, False, "--reference", help="Score every frame against its ground truth (cached per instant).")
SWEEP = option(bool, True, help="Also sweep the splatter's settings and the light estimators' sample counts.")
MAX_DEPTH = option(int, 8, min=1, help="Path-tracing depth.")
AO_DISTANCE = option(float, 0.5, min=0.0, help="Ambient-occlusion ray length (m).")
INSTANT = option(int, 0, "--frame", min=0, help="Render the instant of this frame (camera path, motion, edits).")
FRAME_INDEX = option(int, 0, "--frame", min=0, help="Frame index (jitter, motion).")
FRAME_FLAGS = {  # FrameSettings fields with flags of their own: typed, they override the --settings file
    "lod_bias": option(float, 0.0, help="Added to the continuous LOD: > 0 draws coarser levels."),
    "keep": option(float, 1.0, min=0.01, help="Multiplies the russian-roulette keep rate."),
    "footprint": option(int, 2, min=1, max=4, help="Splat side in pixels."),
    "jitter": option(bool, True, help="Per-frame sub-pixel jitter."),
}
MODEL = option(str | None, None, help="Model name (default: every model).")
RESOLUTION = option(int | None, None, min=8, help="Voxels along the longest side.")
JSON_PATH = option(Path | None, None, "--json", help="Also write the rows as JSON here.")
BUILTIN = argument(str, help="A built-in scene's name.")
OUT_JSON = argument(Path, metavar="OUT.json", help="Scene file to write; sidecars go beside it.")
REALTIME_DIR = argument(Path, help="A folder written by `claybench frame`.")
REFERENCE_DIR = argument(Path, help="A folder written by `claybench gt`.")


def out(default: str) -> Param:
    """``--out`` with its default folder."""
    return option(Path, Path(default), "--out", help="Output folder.")


def runs(default: int, low: int, text: str) -> Param:
    """``--runs``: independent runs (seeds), ``low`` to 64."""
    return option(int, default, min=low, max=64, help=text)


TRUTH = {"spp": SPP, "one_bounce_spp": ONE_BOUNCE_SPP, "seeds": SEEDS, "mesh_factor": MESH_FACTOR, "scale": SCALE}
# … of reference_settings


class Options:
    """A command's options by name (``o.spp``); :meth:`given` picks those typed on the command line."""

    def __init__(self, values: dict, typed: frozenset[str]):
        self.__dict__.update(values)
        self._typed = typed

    def given(self, *names: str) -> dict:
        """Those of ``names`` typed on the command line (at their default value too), with their values."""
        return {name: getattr(self, name) for name in names if name in self._typed}


def takes(**params: Param):
    """Make ``command(o: Options)`` a typer command over ``params`` (name → :class:`Param`, in help order)."""

    def wrap(command):
        @functools.wraps(command)
        def run(ctx: typer.Context, **values):
            # by name: typer keeps click's ParameterSource in a private module
            typed = frozenset(n for n in values if ctx.get_parameter_source(n).name != "DEFAULT")
            return command(Options(values, typed))

        context = inspect.Parameter("ctx", inspect.Parameter.KEYWORD_ONLY, annotation=typer.Context)
        listed = [
            inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=p.default, annotation=p.annotation)
            for name, p in params.items()
        ]
        run.__signature__ = inspect.Signature([context, *listed])
        return run

    return wrap


def open_scene(arg: str) -> tuple[Scene, Path]:
    """A scene file path, or a built-in scene's name when no such file exists; with the folder of its sidecars."""
    if not Path(arg).exists() and arg in builtin.BUILTINS:
        return builtin.get(arg), Path.cwd()
    if not Path(arg).exists() and not arg.endswith(".json"):
        raise ClaybenchError(f"{arg}: no such file, and not a built-in scene ({', '.join(builtin.names())})")
    return load(arg), Path(arg).parent


def gib(value: float | None) -> int | None:
    """``--memory-limit`` in bytes."""
    return None if value is None else int(value * 2**30)


def parse_crop(text: str | None) -> tuple[int, int, int, int] | None:
    """``--crop y0,y1,x0,x1``."""
    if text is None:
        return None
    try:
        box = tuple(int(v) for v in text.split(","))
    except ValueError:
        box = ()
    if len(box) != 4:
        raise ClaybenchError(f"crop: {text!r} is not four integers y0,y1,x0,x1")
    return box


def parse_modes(text: str | None) -> tuple[str, ...] | None:
    """``--modes``: ``all``, or TAA modes separated by commas (each once; checked by the sequence's record)."""
    if text is None:
        return None
    if text.strip() == "all":
        from realtime.settings import TAA_MODES  # here: importing realtime selects the backend

        return TAA_MODES
    return tuple(dict.fromkeys(m.strip() for m in text.split(",") if m.strip()))


def job(o: Options, listen, folder: Path = Path(".")):
    """The :class:`~claybench.jobs.Job` of a command's options (output folder, scene, overwrite, limits), heard by
    ``listen``; ``folder`` holds the scene's sidecars."""
    from .jobs import Job, Limits

    hours = {"max_hours": o.max_hours} if hasattr(o, "max_hours") else {}
    limits = Limits(**hours, memory_bytes=gib(getattr(o, "memory_limit", None)))
    common = {"out_dir": getattr(o, "out_dir", Path(".")), "overwrite": getattr(o, "overwrite", False)}
    return Job(**common, source=getattr(o, "file", "scene"), folder=folder, limits=limits, listen=listen)


def reference_settings(o: Options):
    """The ground truth of ``score``, ``sequence`` and ``tune``: their :data:`TRUTH` options."""
    from offline import ReferenceSettings

    return ReferenceSettings(
        spp=o.spp, one_bounce_spp=o.one_bounce_spp, seeds=o.seeds, mesh_factor=o.mesh_factor, scale=o.scale
    )

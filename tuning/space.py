"""The search space of a tune: each searched ``FrameSettings`` field with its range or its choices, declared as data.

A :class:`Parameter` is ``float`` (``low``, ``high``, optionally ``log``), ``int`` (``low``, ``high``, optionally
``step``; ``log`` too) or ``choice`` (``choices``, any JSON values the field takes). :data:`DEFAULT_SPACE` covers TAA
(mode, α, γ), the AO rays and what they march, the bounce's cascades, rays, reach and filter (not its switch: with
the bounce off the modelled objective drops its stage, so the two would not score the same light), the fog samples,
the splatter's spacing, keep rate and LOD bias, and the imperfect shadow maps' resolution and points. A space can
also be read from a TOML or JSON file (:func:`read_space`) of the form ``[parameters.<field>]`` with those keys,
e.g.::

    [parameters.taa_alpha]
    kind = "float"
    low = 0.03
    high = 0.3
    log = true

    [parameters.ao_rays]
    kind = "choice"
    choices = [1, 2, 4]

Every value a space can give is checked against ``FrameSettings``' own validation when the space is built, so a
trial never fails on a setting the space allows.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from realtime.settings import AO_TRACES, FrameSettings
from shared_scene.errors import ClaybenchError

KINDS = ("float", "int", "choice")


@dataclass(frozen=True)
class Parameter:
    """One searched field (module docstring)."""

    name: str
    kind: str
    low: float | None = None
    high: float | None = None
    log: bool = False
    step: int = 1
    choices: tuple = ()

    def grid(self, points: int) -> list:
        """The values a grid search tries: the choices, every int of the range by ``step`` (at most ``points``,
        evenly spaced), or ``points`` floats evenly spaced (in log where ``log``)."""
        if self.kind == "choice":
            return list(self.choices)
        if self.kind == "int":
            values = list(range(int(self.low), int(self.high) + 1, self.step))
            if len(values) <= points:
                return values
            return sorted({values[round(i * (len(values) - 1) / (points - 1))] for i in range(points)})
        if points == 1:
            return [self.low]
        if self.log:
            a, b = math.log(self.low), math.log(self.high)
            return [math.exp(a + (b - a) * i / (points - 1)) for i in range(points)]
        return [self.low + (self.high - self.low) * i / (points - 1) for i in range(points)]

    def corners(self) -> list:
        """The values that bound it (its ends, or every choice): what :class:`SearchSpace` validates."""
        return list(self.choices) if self.kind == "choice" else [self.low, self.high]


@dataclass(frozen=True)
class SearchSpace:
    """Parameters searched on top of ``base`` settings."""

    parameters: tuple[Parameter, ...]
    base: FrameSettings = field(default_factory=FrameSettings)

    def __post_init__(self):
        fields = {f.name for f in dataclasses.fields(FrameSettings)}
        for p in self.parameters:
            where = f"space: parameters.{p.name}"
            if p.name not in fields:
                raise ClaybenchError(f"{where}: not a FrameSettings field")
            if p.kind not in KINDS:
                raise ClaybenchError(f"{where}.kind: must be one of {KINDS}, not {p.kind!r}")
            if p.kind == "choice" and not p.choices:
                raise ClaybenchError(f"{where}.choices: a choice needs at least one value")
            if p.kind != "choice" and (p.low is None or p.high is None or not p.low <= p.high):
                raise ClaybenchError(f"{where}: needs low <= high")
            if p.log and p.kind != "choice" and p.low <= 0:
                raise ClaybenchError(f"{where}.low: a log range must start above 0")
            for value in p.corners():
                try:
                    self.base.replace(**{p.name: value})
                except (ClaybenchError, TypeError, ValueError) as exc:
                    raise ClaybenchError(f"{where}: the value {value!r} is not a valid setting: {exc}") from None

    def settings(self, values: dict) -> FrameSettings:
        """The base settings with a trial's values."""
        return self.base.replace(**values)

    def grid(self, points: int = 3) -> list[dict]:
        """Every combination of the parameters' :meth:`Parameter.grid` values."""
        names = [p.name for p in self.parameters]
        return [
            dict(zip(names, combo, strict=True))
            for combo in itertools.product(*(p.grid(points) for p in self.parameters))
        ]

    def as_dict(self) -> dict:
        """The space as the file format (module docstring) reads it."""
        out = {}
        for p in self.parameters:
            entry = {"kind": p.kind}
            if p.kind == "choice":
                entry["choices"] = list(p.choices)
            else:
                entry.update(low=p.low, high=p.high, log=p.log)
                if p.kind == "int":
                    entry["step"] = p.step
            out[p.name] = entry
        return {"parameters": out}


DEFAULT_SPACE = SearchSpace(
    (
        Parameter("taa", "choice", choices=("clamp", "variance", "geometric")),
        Parameter("taa_alpha", "float", 0.03, 0.3, log=True),
        Parameter("taa_gamma", "float", 0.5, 2.0),
        Parameter("ao_rays", "choice", choices=(1, 2, 4, 8)),
        Parameter("ao_trace", "choice", choices=AO_TRACES),
        Parameter("ao_thickness", "float", 0.02, 0.5, log=True),
        Parameter("ao_handoff", "float", 1.0, 8.0),
        Parameter("ao_lift", "float", 1.0, 2.5),
        Parameter("ao_cascade_size", "choice", choices=(64, 128)),
        Parameter("bounce_cascade_size", "choice", choices=(16, 32)),
        Parameter("bounce_filter", "int", 0, 4),
        Parameter("bounce_rays", "choice", choices=(0, 1, 2, 4)),
        Parameter("bounce_distance", "float", 1.0, 8.0, log=True),
        Parameter("fog_samples", "int", 1, 4),
        Parameter("spacing", "float", 0.7, 1.5),
        Parameter("keep", "float", 0.5, 1.5),
        Parameter("lod_bias", "float", -0.5, 1.0),
        Parameter("ism_resolution", "choice", choices=(64, 128, 256)),
        Parameter("ism_points", "choice", choices=(16384, 65536, 262144)),
    )
)


def read_space(path: Path) -> SearchSpace:
    """A space from a TOML or JSON file (module docstring); a :class:`ClaybenchError` naming the file and the field
    that is wrong."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
        document = tomllib.loads(text) if path.suffix.lower() == ".toml" else json.loads(text)
    except FileNotFoundError:
        raise ClaybenchError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError, ValueError, tomllib.TOMLDecodeError) as exc:
        raise ClaybenchError(f"{path}: not a readable space file ({exc})") from None
    entries = document.get("parameters") if isinstance(document, dict) else None
    if not isinstance(entries, dict) or not entries:
        raise ClaybenchError(f"{path}: parameters: a table of at least one FrameSettings field")
    parameters = []
    for name, entry in entries.items():
        if not isinstance(entry, dict):
            raise ClaybenchError(f"{path}: parameters.{name}: must be a table of kind, low, high, log, step, choices")
        unknown = set(entry) - {"kind", "low", "high", "log", "step", "choices"}
        if unknown:
            raise ClaybenchError(f"{path}: parameters.{name}.{sorted(unknown)[0]}: unknown key")
        try:
            parameters.append(Parameter(name, **{**entry, "choices": tuple(entry.get("choices", ()))}))
        except TypeError as exc:
            raise ClaybenchError(f"{path}: parameters.{name}: {exc}") from None
    try:
        return SearchSpace(tuple(parameters))
    except ClaybenchError as exc:
        raise ClaybenchError(f"{path}: {exc}") from None

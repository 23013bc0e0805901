"""Errors that name the file and the field path, e.g. ``scene.json: models[0].edits[12].radius: must be > 0``.

Validators in this package follow one convention: a message may begin with ``field: `` (a path relative to the
record being validated), which :func:`from_validation_error` appends to the record's location.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from pydantic import ValidationError

# Discriminated-union tags that pydantic inserts into error locations; they are not part of the field path.
_UNION_TAGS = {
    "ellipsoid",
    "cuboid",
    "cylinder",
    "cone",
    "torus",
    "biscuit",
    "markoid",
    "triangular_prism",
    "pyramid",
    "stroke",
    "sun",
    "spot",
    "point",
    "constant",
    "gradient_sky",
    "envmap",
}
_RELATIVE_FIELD = re.compile(
    r"^([A-Za-z_][A-Za-z0-9_]*(?:\[\d+\])?(?:\.[A-Za-z_][A-Za-z0-9_]*(?:\[\d+\])?)*): (.*)$", re.S
)


class ClaybenchError(Exception):
    """An error the CLI reports in one clear message with exit code 2, without a traceback."""


class DamagedEntry(Exception):
    """A cache entry that is not what was written (truncated, emptied, edited): the reason; the caller rebuilds it."""


class ClaybenchWarning(UserWarning):
    """Something the user should know that does not stop the work (a damaged cache entry rebuilt); the CLI prints it
    on one line."""


@dataclass(frozen=True)
class Issue:
    path: str  # field path, "" for the whole document
    message: str


class SceneError(ClaybenchError):
    def __init__(self, file: str, issues: list[Issue]):
        self.file = file
        self.issues = issues
        super().__init__(str(self))

    def __str__(self) -> str:
        return "\n".join(f"{self.file}: {i.path + ': ' if i.path else ''}{i.message}" for i in self.issues)


def format_loc(loc: tuple) -> str:
    out = ""
    for i, part in enumerate(loc):
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in _UNION_TAGS and i > 0 and (isinstance(loc[i - 1], int) or loc[i - 1] == "environment"):
            continue
        else:
            out += f".{part}" if out else str(part)
    return out


def _kind(ctx: dict) -> str:
    """What a discriminated union's tag names: a primitive, a light or an environment."""
    expected = ctx.get("expected_tags", "")
    for word, kind in (("'ellipsoid'", "primitive"), ("'sun'", "light type"), ("'constant'", "environment type")):
        if word in expected:
            return kind
    return ctx["discriminator"].strip("'")


def _message(err: dict) -> tuple[str, str]:
    """(relative path, message) for one pydantic error dict."""
    kind, ctx = err["type"], err.get("ctx", {})
    simple = {
        "greater_than": lambda: f"must be > {ctx['gt']}",
        "greater_than_equal": lambda: f"must be >= {ctx['ge']}",
        "less_than": lambda: f"must be < {ctx['lt']}",
        "less_than_equal": lambda: f"must be <= {ctx['le']}",
        "finite_number": lambda: "must be finite (NaN and infinity are not allowed)",
        "float_type": lambda: "must be a number",
        "float_parsing": lambda: "must be a number",
        "int_type": lambda: "must be an integer",
        "int_parsing": lambda: "must be an integer",
        "int_from_float": lambda: "must be an integer",
        "string_type": lambda: "must be a string",
        "extra_forbidden": lambda: "unknown field",
        "missing": lambda: "required field is missing",
        "literal_error": lambda: f"must be {ctx['expected']}",
        "union_tag_invalid": lambda: f"unknown {_kind(ctx)} {ctx['tag']!r} (expected one of {ctx['expected_tags']})",
        "union_tag_not_found": lambda: f"missing {ctx['discriminator']} (the record's kind)",
        "tuple_type": lambda: "must be a list",
        "too_short": lambda: f"must have {ctx.get('min_length')} items, got {ctx.get('actual_length')}",
        "too_long": lambda: f"must have at most {ctx.get('max_length')} items",
        "string_pattern_mismatch": lambda: "may contain only letters, digits, '_', '.' and '-'",
        "model_type": lambda: "must be an object",
        "model_attributes_type": lambda: "must be an object",
    }
    if kind in simple:
        return "", simple[kind]()
    msg = err["msg"]
    if kind == "value_error":
        msg = msg.removeprefix("Value error, ")
        m = _RELATIVE_FIELD.match(msg)
        if m:
            return m.group(1), m.group(2)
    return "", msg[:1].lower() + msg[1:]


def from_validation_error(file: str, exc: ValidationError, prefix: str = "") -> SceneError:
    issues = []
    for err in exc.errors(include_url=False):
        base = format_loc(tuple(err["loc"]))
        rel, msg = _message(err)
        path = ".".join(p for p in (prefix, base) if p)
        if rel:
            path = f"{path}.{rel}" if path else rel
        issues.append(Issue(path.replace(".[", "["), msg))
    return SceneError(file, issues)

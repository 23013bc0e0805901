"""A loose splat's brush: its alpha α(u, v) and colour c(u, v) over the splat's square, (u, v) ∈ [0, 1]², defined
once for the realtime mini clouds (:mod:`realtime.loose`) and the ground truth's masks (:mod:`offline.splats`).

- A built-in brush (``LooseStyle.brush``): α by the formula of :func:`shared_scene.splat_style.brush_alpha`, c white.
- An image (``LooseStyle.texture``, a PNG in the scene's folder, at most :data:`MAX_TEXTURE_SIDE` texels a side):
  α its alpha channel (an image without one must be grey, its grey level the alpha, c white), c its RGB decoded
  from sRGB to linear; row 0 (the image's top) at v = 0, texel (i, j)'s centre at ((i + ½) / W, (j + ½) / H), and
  between centres bilinear, clamped at the edges, as Mitsuba's ``bitmap`` texture reads the same texels.

The seed's albedo (and its tint) multiplies c.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from PIL import Image

from .errors import Issue, SceneError
from .scene import Scene
from .splat_style import BRUSHES, LooseStyle, brush_alpha

MAX_TEXTURE_SIDE = 1024


@dataclass(frozen=True, eq=False)
class Brush:
    """A built-in brush (``texels`` None) or an image's texels (module docstring)."""

    name: str  # the built-in's name, or the image's path relative to the scene's folder
    texels: np.ndarray | None = field(default=None, repr=False)  # (H, W, 4) float64: linear RGB and alpha

    @property
    def coloured(self) -> bool:
        """Whether c differs from white anywhere."""
        return self.texels is not None and bool(np.any(self.texels[..., :3] != 1.0))

    def alpha(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """α at (u, v) (module docstring)."""
        if self.texels is None:
            return brush_alpha(self.name, u, v)
        return bilinear(self.texels[..., 3], u, v)

    def colour(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """c at (u, v), (…, 3) linear."""
        if self.texels is None:
            return np.ones((*np.shape(u), 3))
        return np.stack([bilinear(self.texels[..., k], u, v) for k in range(3)], -1)


def bilinear(texels: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The (H, W) ``texels`` at (u, v): bilinear between texel centres, clamped at the edges (module docstring)."""
    h, w = texels.shape
    x, y = np.asarray(u) * w - 0.5, np.asarray(v) * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = x - x0, y - y0

    def at(i, j):
        return texels[np.clip(j, 0, h - 1).astype(np.int64), np.clip(i, 0, w - 1).astype(np.int64)]

    top = at(x0, y0) * (1.0 - fx) + at(x0 + 1, y0) * fx
    bottom = at(x0, y0 + 1) * (1.0 - fx) + at(x0 + 1, y0 + 1) * fx
    return top * (1.0 - fy) + bottom * fy


def srgb_to_linear(x: np.ndarray) -> np.ndarray:
    """The inverse of the sRGB transfer function (IEC 61966-2-1)."""
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)


def texture_fields(scene: Scene) -> list[tuple[str, str]]:
    """(field, path) of every model's texture, in model order."""
    return [(f"models[{i}].style.texture", m.style.texture) for i, m in enumerate(scene.models)
            if m.style is not None and m.style.texture is not None]  # fmt: skip


def texture_issues(scene: Scene, folder: Path) -> list[Issue]:
    """Every texture of ``scene`` that is not a readable PNG inside ``folder`` (module docstring), as field issues."""
    issues = []
    for where, path in texture_fields(scene):
        target = (Path(folder) / path).resolve()
        if not target.is_relative_to(Path(folder).resolve()):
            issues.append(Issue(where, "must stay inside the scene file's folder"))
        elif not target.is_file():
            issues.append(Issue(where, f"texture {path!r} not found"))
        elif isinstance(texels := read_texture(target), str):
            issues.append(Issue(where, f"texture {path!r}: {texels}"))
    return issues


def brush_of(style: LooseStyle, folder: Path, source: str = "scene") -> Brush:
    """The brush ``style`` draws: its texture read from ``folder`` (a :class:`SceneError` naming ``source`` and the
    field when it cannot be), else its built-in brush."""
    if style.texture is None:
        return Brush(style.brush)
    target = Path(folder) / style.texture
    texels = read_texture(target) if target.is_file() else f"texture {style.texture!r} not found"
    if isinstance(texels, str):
        raise SceneError(source, [Issue("style.texture", texels)])
    return Brush(style.texture, texels)


def read_texture(path: Path) -> np.ndarray | str:
    """The texels of the PNG at ``path`` (module docstring), or why it is none. Read once per file version."""
    stat = Path(path).stat()
    return _read_texture(str(path), stat.st_size, stat.st_mtime_ns)


@functools.lru_cache(maxsize=32)
def _read_texture(path: str, size: int, mtime_ns: int) -> np.ndarray | str:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(path) as image:
                if image.format != "PNG":
                    return f"a {image.format or 'unknown'} file: textures are PNG images"
                w, h = image.size
                if max(w, h) > MAX_TEXTURE_SIDE:
                    return f"{w}×{h} texels: at most {MAX_TEXTURE_SIDE} a side"
                has_alpha = "A" in image.getbands() or "transparency" in image.info
                if image.mode in ("RGB", "P") and not has_alpha:
                    return "a colour image without an alpha channel: give RGBA, or a grey image for the alpha alone"
                grey = image.mode in ("1", "L", "I", "I;16", "I;16B", "F")
                data = np.asarray(image if grey else image.convert("RGBA"), dtype=np.float64)
    except (OSError, ValueError, SyntaxError, Image.DecompressionBombWarning, Image.DecompressionBombError):
        return "not a readable PNG image (damaged or truncated)"
    if grey:
        full = {"1": 1.0, "L": 255.0, "F": 1.0}.get(image.mode, 65535.0)
        alpha = np.clip(data / full, 0.0, 1.0)
        return np.concatenate([np.ones((*alpha.shape, 3)), alpha[..., None]], -1)
    texels = data / 255.0
    texels[..., :3] = srgb_to_linear(texels[..., :3])
    return texels


def scene_brushes(brushes) -> tuple[Brush, ...]:
    """The brushes of a scene in one order, each once: every built-in (:data:`BRUSHES` order), then the images by
    name (``brushes``: those its loose models draw)."""
    images = {b.name: b for b in brushes if b.texels is not None}
    return (*(Brush(b) for b in BRUSHES), *(images[n] for n in sorted(images)))


def brush_index(brushes: tuple[Brush, ...], brush: Brush) -> int:
    """Where ``brush`` is in :func:`scene_brushes`' order."""
    return [b.name for b in brushes].index(brush.name)

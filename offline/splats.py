"""The ground truth of a loose model: the same splats as geometry. Each seed (:mod:`shared_scene.splat_seeds`, the
realtime splatter's own) is one square of its size, centred on it, its axes those the realtime splatter draws
(:func:`splat_squares`: the tangent plane of the seed's normal, or the view plane of the reference's camera for
``orient = camera``, built per instance so that a rotated one faces the camera too, turned by the seed's angle),
its texture coordinates (u, v) ∈ [0, 1]² running along them as the mini clouds' samples do, the seed's normal at
its four vertices (the shading normal, as the realtime gbuffer takes it) and the seed's albedo and roughness. Its
opacity is the brush's alpha as a bitmap (:func:`brush_bitmap`: an image's texels, a built-in's at the centres of
:data:`TEXELS`² texels): Mitsuba's ``mask`` over the project's BSDF for the radiance, and the one-bounce pass's
own lookups (:mod:`offline.opacity`). A brush's colour multiplies the BSDF's base colour (:func:`splat_bsdf`,
through :func:`register_product`'s texture)."""

from __future__ import annotations

from dataclasses import dataclass

import mitsuba as mi
import numpy as np

from shared_scene.camera import CameraFrame
from shared_scene.field import evaluate
from shared_scene.scene import Camera, Model
from shared_scene.splat_brush import Brush
from shared_scene.splat_seeds import Seeds, seeds_of, turned

from .mesh import Mesh
from .variant import mitsuba_variant

TEXELS = 256  # per side of a brush's opacity bitmap


def model_seeds(model: Model) -> Seeds:
    """The seeds of a loose model, from its level-0 field (the model's own sampling), as the realtime build takes
    them."""
    field, _ = evaluate(model)
    return seeds_of(field, model.style)


@dataclass(frozen=True)
class Squares:
    """A loose model's squares: centres and half-side axes in the model's space, or for ``facing`` the half-side
    axes in the world (the camera's right and up turned by each seed's angle, as the realtime splatter draws them)."""

    centre: np.ndarray  # (n, 3)
    axis_u: np.ndarray  # (n, 3), |axis_u| = side / 2
    axis_v: np.ndarray
    facing: bool

    def vertices(self, rotation: np.ndarray | None = None) -> np.ndarray:
        """The squares' corners (4 per square, (-1, -1), (1, -1), (1, 1), (-1, 1) along the axes) in the space of
        the model drawn by an instance of ``rotation`` (3 × 3; None the identity): a facing square's axes are taken
        back through it, ``a_model = Rᵀ a_world``, so the instance's pose turns them to face the camera again."""
        u, v = self.axis_u, self.axis_v
        if self.facing and rotation is not None:
            u, v = u @ rotation, v @ rotation
        return np.stack([self.centre + a * u + b * v for a, b in CORNERS], 1).reshape(-1, 3)


CORNERS = ((-1, -1), (1, -1), (1, 1), (-1, 1))  # a square's corners along its axes, texture coordinates (a+1)/2


def splat_squares(seeds: Seeds, camera: Camera, facing: bool) -> Squares:
    """Each seed's :class:`Squares` entry, as :func:`realtime.loose.kernel.splat_axes` forms its axes: along the
    surface, or for ``facing`` the reference camera's right and up turned by the seed's angle."""
    u, v = seeds.axis_u, seeds.axis_v
    if facing:
        frame = CameraFrame.of(camera)
        right, up = (np.broadcast_to(np.asarray(a, dtype=np.float64), u.shape) for a in (frame.right, frame.up))
        u, v = turned(right, up, seeds.angle)
    half = 0.5 * seeds.size[:, None]
    return Squares(seeds.position, u * half, v * half, facing)


def splat_mesh(model: Model, camera: Camera):
    """The loose model's splats as one mesh of squares (module docstring), facing squares as an instance that is not
    rotated draws them: (Mesh, per-vertex albedo, roughness, normal, uv, Squares, Seeds)."""
    seeds = model_seeds(model)
    squares = splat_squares(seeds, camera, model.style.orient == "camera")
    vertices = squares.vertices()
    uv = np.tile(0.5 * (np.asarray(CORNERS, dtype=np.float64) + 1.0), (seeds.count, 1))
    first = 4 * np.arange(seeds.count, dtype=np.uint32)[:, None]
    faces = np.concatenate([first + [0, 1, 2], first + [0, 2, 3]], 1).reshape(-1, 3)
    repeat = np.repeat
    mesh = Mesh(vertices, faces.astype(np.uint32), np.zeros(len(vertices), np.int64), np.zeros(len(vertices), bool))
    albedo, roughness, normal = repeat(seeds.albedo, 4, 0), repeat(seeds.roughness, 4), repeat(seeds.normal, 4, 0)
    return mesh, albedo, roughness, normal, uv, squares, seeds


def brush_bitmap(brush: Brush, colour: bool = False) -> dict:
    """The brush's alpha (or with ``colour`` its colour) as a ``load_dict`` bitmap texture, row v (v = 0 the first),
    read bilinearly and clamped at the edges: an image's own texels, so that Mitsuba reads the very function
    :meth:`Brush.alpha` defines, or a built-in's at the centres of :data:`TEXELS`² texels."""
    mitsuba_variant()
    if brush.texels is not None:
        texels = brush.texels[..., :3] if colour else brush.texels[..., 3:]
    else:
        t = (np.arange(TEXELS) + 0.5) / TEXELS
        u, v = np.meshgrid(t, t)
        texels = brush.colour(u, v) if colour else brush.alpha(u, v)[..., None]
    bitmap = mi.Bitmap(np.ascontiguousarray(texels, dtype=np.float32))
    return {"type": "bitmap", "bitmap": bitmap, "raw": True, "wrap_mode": "clamp"}


PRODUCT = "claybench_product"  # the plugin name of :func:`register_product`'s texture
_REGISTERED: set[str] = set()


def register_product() -> None:
    """Register (once per variant) the texture ``a · b`` of two textures ``a`` and ``b``: a splat's albedo (its
    vertices') times its brush's colour. Its class is the variant's own, so it is made here, once a variant is
    set."""
    variant = mitsuba_variant()
    if variant in _REGISTERED:
        return

    class Product(mi.Texture):
        def __init__(self, props):
            super().__init__(props)
            self.a, self.b = props["a"], props["b"]

        def eval(self, si, active=True):
            return self.a.eval(si, active) * self.b.eval(si, active)

        def eval_1(self, si, active=True):
            return self.a.eval_1(si, active) * self.b.eval_1(si, active)

        def mean(self):
            return self.a.mean() * self.b.mean()

        def traverse(self, callback):
            """Nothing to differentiate: the reference renders, it does not optimise."""

    mi.register_texture(PRODUCT, Product)
    _REGISTERED.add(variant)


def splat_bsdf(bsdf: dict, brush: Brush) -> dict:
    """``bsdf`` (a ``load_dict`` dictionary) for the splats of ``brush``: its ``base_color`` times the brush's colour
    where the brush has one, else unchanged."""
    if not brush.coloured or "base_color" not in bsdf:
        return bsdf
    register_product()
    colour = {"type": PRODUCT, "a": bsdf["base_color"], "b": brush_bitmap(brush, colour=True)}
    return {**bsdf, "base_color": colour}

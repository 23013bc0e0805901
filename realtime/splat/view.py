"""The camera and the frame's knobs as the splatter's kernels see them."""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr

from shared_scene.backend import array_module
from shared_scene.camera import CameraFrame
from shared_scene.scene import Scene

from ..sampling import frame_jitter
from ..settings import FrameSettings

_m = array_module()
Float, UInt32, Array3f = _m.Float, _m.UInt32, _m.Array3f


@dataclass(frozen=True)
class View:
    """The camera and the frame's knobs as the kernels use them. Every number is an opaque Dr.Jit scalar, so a new
    camera, seed, frame or setting reuses the compiled kernels; ``thin`` (a lens or not) and ``caster`` (a light's
    view, whose splats are drawn inside silhouettes: :mod:`realtime.splat`) change their code."""

    frame: CameraFrame
    thin: bool
    caster: bool
    f_px: object  # pixels per unit of screen-space tangent
    near: object
    aperture: object
    focus: object
    tx: object  # tan(fov_y / 2) · aspect
    ty: object  # tan(fov_y / 2)
    spacing: object
    keep: object
    lod_scale: object  # 2^(-lod_bias)
    jitter: tuple  # (jx, jy) of this frame, 0 without jitter
    seed: object  # UInt32
    frame_index: object  # UInt32

    @classmethod
    def of(cls, scene: Scene, settings: FrameSettings, seed: int, frame_index: int, caster: bool = False) -> View:
        cam = scene.camera
        frame = CameraFrame.of(cam)
        thin = cam.type == "thin_lens"

        def f(x):
            return dr.opaque(Float, float(x))

        jitter = frame_jitter(seed, frame_index) if settings.jitter else (0.0, 0.0)
        return cls(
            frame,
            thin,
            caster,
            f(frame.height / (2.0 * frame.tan_half_fov)),
            f(cam.near_clip),
            f(cam.aperture_radius if thin else 0.0),
            f(cam.focus_distance or 1.0),
            f(frame.tan_half_fov * frame.aspect),
            f(frame.tan_half_fov),
            f(settings.spacing),
            f(settings.keep),
            f(2.0 ** (-settings.lod_bias)),
            (f(jitter[0]), f(jitter[1])),
            dr.opaque(UInt32, seed & 0xFFFFFFFF),
            dr.opaque(UInt32, frame_index & 0xFFFFFFFF),
        )

    def vec(self, name: str):
        return Array3f(*(dr.opaque(Float, float(x)) for x in getattr(self.frame, name)))

    def pixel_ray(self, pixel):
        """The camera rays through the pixels' sample positions (each centre less the frame's jitter), reaching
        depth 1 along the forward axis (unnormalised)."""
        w, h = self.frame.width, self.frame.height
        sx = ((Float(pixel % w) + 0.5 - self.jitter[0]) * (2.0 / w) - 1.0) * self.tx
        sy = (1.0 - (Float(pixel // w) + 0.5 - self.jitter[1]) * (2.0 / h)) * self.ty
        return self.vec("forward") + sx * self.vec("right") + sy * self.vec("up")

    def project(self, p, direction: bool = False):
        """(x, y, z): continuous pixel coordinates (pixel (i, j) spans [i, i+1) × [j, j+1)) and view depth of world
        points ``p``, or of directions ``p`` seen at infinity with ``direction``: the inverse of :meth:`pixel_ray`
        without the jitter."""
        w, h = self.frame.width, self.frame.height
        rel = p if direction else p - self.vec("position")
        z = dr.dot(rel, self.vec("forward"))
        x = (dr.dot(rel, self.vec("right")) / (z * self.tx) + 1.0) * (0.5 * w)
        y = (1.0 - dr.dot(rel, self.vec("up")) / (z * self.ty)) * (0.5 * h)
        return x, y, z

    def coc_world(self, depth):
        """Lateral displacement, in metres at ``depth``, of a thin lens's largest circle of confusion there."""
        return self.aperture * dr.abs(depth - self.focus) / self.focus

"""The shared camera model maps pixels to the same rays as Mitsuba's sensors, and projection inverts it."""

from __future__ import annotations

import mitsuba as mi
import numpy as np
import pytest

from offline.variant import mitsuba_variant
from shared_scene.camera import CameraFrame
from shared_scene.scene import Camera

mitsuba_variant()

CAMERAS = [
    Camera(position=(0.3, 1.2, 3.5), target=(0.0, 0.4, 0.0), fov_y=40.0, resolution=(64, 36)),
    Camera(position=(-2.0, 0.5, -1.0), target=(0.5, 0.6, 0.2), up=(0.1, 1.0, 0.0), fov_y=75.0, resolution=(48, 80)),
    Camera(
        type="thin_lens",
        position=(0.0, 1.0, 4.0),
        target=(0.0, 0.5, 0.0),
        fov_y=30.0,
        resolution=(80, 60),
        aperture_radius=0.05,
        focus_distance=3.2,
    ),
]


def mitsuba_sensor(cam: Camera):
    w, h = cam.resolution
    sensor = {
        "type": "perspective" if cam.type == "pinhole" else "thinlens",
        "fov": cam.fov_y,
        "fov_axis": "y",
        "to_world": mi.ScalarTransform4f().look_at(origin=cam.position, target=cam.target, up=cam.up),
        "film": {"type": "hdrfilm", "width": w, "height": h, "rfilter": {"type": "box"}},
    }
    if cam.type == "thin_lens":
        sensor.update(aperture_radius=cam.aperture_radius, focus_distance=cam.focus_distance)
    return mi.load_dict(sensor)


@pytest.mark.parametrize("cam", CAMERAS, ids=["pinhole", "tilted", "thin_lens"])
def test_pixels_map_to_mitsubas_rays(cam):
    rng = np.random.default_rng(7)
    w, h = cam.resolution
    px, py = rng.uniform(0, w, 200), rng.uniform(0, h, 200)
    lens = rng.uniform(0, 1, (200, 2))
    frame = CameraFrame.of(cam)
    if cam.type == "pinhole":
        o, d = frame.pinhole_ray(px, py)
    else:
        o, d = frame.thin_lens_ray(px, py, lens, cam.aperture_radius, cam.focus_distance)
    ray, _ = mitsuba_sensor(cam).sample_ray(0.0, 0.5, mi.Point2f(px / w, py / h), mi.Point2f(lens[:, 0], lens[:, 1]))
    md = np.stack([np.asarray(c) for c in ray.d], -1)
    mo = np.stack([np.asarray(c) for c in ray.o], -1)
    angle = np.degrees(np.arctan2(np.linalg.norm(np.cross(md, d), axis=-1), np.sum(md * d, -1)))
    pixel_angle = np.degrees(2 * np.arctan(frame.tan_half_fov) / h)
    assert angle.max() < 1e-3 * pixel_angle  # a thousandth of a pixel
    # Mitsuba starts rays at the near clip plane: its origin lies on our ray.
    along = np.sum((mo - o) * d, -1)
    assert np.abs(mo - (o + along[:, None] * d)).max() < 1e-5


def test_projection_inverts_the_pinhole_ray():
    frame = CameraFrame.of(CAMERAS[1])
    rng = np.random.default_rng(1)
    px, py = rng.uniform(0, 48, 100), rng.uniform(0, 80, 100)
    o, d = frame.pinhole_ray(px, py)
    t = rng.uniform(0.5, 20, 100)
    x, y, depth = frame.project(o + t[:, None] * d)
    np.testing.assert_allclose(x, px, atol=1e-9)
    np.testing.assert_allclose(y, py, atol=1e-9)
    np.testing.assert_allclose(depth, t * (d @ frame.forward), rtol=1e-12)

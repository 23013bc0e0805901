"""The lights' one interface (shared_scene.lights.base): a light type defined only through it is handled end to end
by both renderers, and one declaring what the frame does not implement is refused by name."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
import pytest

from comparisons.shadows import shadow_scores
from offline import ReferenceSettings, render_reference
from realtime import FrameSettings, render_frames
from shared_scene import builtin
from shared_scene.errors import ClaybenchError
from shared_scene.lights import Category, FogSampling, Light, Point, ShadowProjection
from shared_scene.lights.point import local_rays
from shared_scene.scene import Box, Fog

FOG = Fog(sigma_s=0.3, sigma_a=0.05, bounds=Box(min=(-3.0, -1.0, -3.0), max=(3.0, 3.0, 3.0)))
SCENE = builtin.get("tiny").scaled(0.15).model_copy(update={"fog": FOG})
# The scene's lights field names the project's types: serialising (for its identity) another warns, and says so.
pytestmark = pytest.mark.filterwarnings("ignore:Pydantic serializer warnings")
AT, POWER = (0.6, 1.2, 0.9), 6.0


class Lamp(Light):
    """A light type no module of the project knows: isotropic, at a point, written against the interface alone."""

    category: ClassVar = Category.LOCAL
    shadow: ClassVar = ShadowProjection.DUAL_PARABOLOID
    fog_sampling: ClassVar = FogSampling.EQUIANGULAR

    type: Literal["lamp"] = "lamp"
    position: tuple[float, float, float]
    watts_per_sr: float

    def incident(self, p):
        return Point(position=self.position, intensity=self.watts_per_sr).incident(p)

    def rays(self, p):
        return local_rays(self.position, p)

    def emitter(self):
        return {"type": "point", "position": list(self.position), "intensity": {"type": "rgb", "value": [6.0] * 3}}


def lit_by(light):
    return SCENE.model_copy(update={"lights": (light,)})


def test_a_new_light_type_is_handled_through_the_interface_end_to_end():
    """A scene lit by the lamp renders, frame and ground truth, exactly as the same scene lit by the point light
    it equals: no stage, shadow map, fog estimator, shadow score or emitter looks at the type's name."""
    lamp, point = lit_by(Lamp(position=AT, watts_per_sr=POWER)), lit_by(Point(position=AT, intensity=POWER))
    frames = [render_frames(s, FrameSettings(), runs=1, seed=5) for s in (lamp, point)]
    for name in ("radiance", "direct.light_0", "fog"):
        np.testing.assert_array_equal(frames[0].layers[0][name], frames[1].layers[0][name])
    assert frames[0].layers[0]["fog"].max() > 0 and frames[0].visibility[0][0].min() < 1  # fogged and shadowed
    assert shadow_scores(frames[0], lamp) == shadow_scores(frames[1], point)
    settings = ReferenceSettings(spp=2, seeds=2, mesh_factor=0.5, scale=1.0)
    truth = [render_reference(s, settings).stages["direct.light_0"].mean for s in (lamp, point)]
    np.testing.assert_array_equal(truth[0], truth[1])


def test_a_light_declaring_what_the_frame_does_not_implement_is_refused_by_name():
    class CubeLamp(Lamp):
        shadow: ClassVar = "cube_map"

    class FoggyLamp(Lamp):
        fog_sampling: ClassVar = "photon_beams"

    with pytest.raises(ClaybenchError, match=r"lights\[0\]\.shadow: the realtime shadows implements .*'cube_map'"):
        render_frames(lit_by(CubeLamp(position=AT, watts_per_sr=POWER)), FrameSettings())
    with pytest.raises(ClaybenchError, match=r"lights\[0\]\.fog_sampling: the realtime fog .*'photon_beams'"):
        render_frames(lit_by(FoggyLamp(position=AT, watts_per_sr=POWER)), FrameSettings(shadows=False))


def test_a_light_that_is_not_one_is_refused_by_name():
    with pytest.raises(ClaybenchError, match=r"lights\[0\]: Fog is not a light type"):
        render_frames(lit_by(Fog()), FrameSettings())


def test_declarations_must_fit_the_category():
    with pytest.raises(TypeError, match="Marching.fog_sampling: march is for directional lights, not local"):

        class Marching(Lamp):
            fog_sampling: ClassVar = FogSampling.MARCH

"""The Dreams-style realtime path in Dr.Jit: point clouds with LODs, the compute splatter, the frame as an ordered
tuple of stages over one contract (:data:`realtime.frame.STAGES`, :mod:`realtime.frame.stage`).

``render_frames(scene, FrameSettings(...), runs) -> Frames``; ``build_points(scene)`` once per scene when several
calls splat the same models; ``render_sequence(scene, FrameSettings(...), frames, runs)`` yields the frames of a
moving scene in order, with TAA (:mod:`realtime.sequence`). The field's sparse evaluator both sides use lives in
:mod:`shared_scene.field`. Importing it selects the Dr.Jit backend (:mod:`shared_scene.backend`).
"""

from .frames import Frames, build_points, render_frames
from .sequence import SequenceFrame, render_sequence
from .settings import FrameSettings

__all__ = ["FrameSettings", "Frames", "SequenceFrame", "build_points", "render_frames", "render_sequence"]

"""What a realtime frame takes from the reference it is scored against, so the two measure the same thing."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from offline import ReferenceSettings
    from realtime import FrameSettings


def scored_against(frame: FrameSettings, reference: ReferenceSettings) -> FrameSettings:
    """``frame`` as scored against ``reference``: its AO rays reach the reference's ``ao_distance``."""
    return frame.replace(ao_distance=reference.ao_distance)

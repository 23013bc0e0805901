"""Progress reports from long stages: ``on_progress(task, done, total)``, called as work completes, so that only the
caller (the CLI) knows how to show it. ``done == total`` ends a task."""

from __future__ import annotations

from collections.abc import Callable

Progress = Callable[[str, int, int], None]


def silent(task: str, done: int, total: int) -> None:
    """The default: report nothing."""

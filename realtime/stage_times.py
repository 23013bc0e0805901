"""Wall time per stage of a realtime run, for ``frame.json`` and the CLI: each stage is timed from a synchronised
start (``dr.sync_thread()``) to its synchronised end, so kernels launched by one stage are not billed to the next."""

from __future__ import annotations

import time
from contextlib import contextmanager

import drjit as dr


class StageTimes:
    """Milliseconds per stage name, summed over the stage's calls."""

    def __init__(self):
        self.ms: dict[str, float] = {}

    @contextmanager
    def __call__(self, name: str):
        dr.sync_thread()
        start = time.perf_counter()
        yield
        dr.sync_thread()
        self.ms[name] = self.ms.get(name, 0.0) + 1e3 * (time.perf_counter() - start)

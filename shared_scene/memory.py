"""How much memory this machine can give a job: the kernel's estimate of what is available now, which jobs compare
their measured-per-unit estimates against before they allocate (``--memory-limit`` overrides it)."""

from __future__ import annotations

import os
from pathlib import Path


def available_bytes() -> int:
    """``MemAvailable`` from ``/proc/meminfo``, else the free physical pages."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")

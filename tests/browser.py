"""Headless Chromium for the report tests: where it is, and a page's health as its script records it."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

CHROMIUM = next((p for p in (shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome")) if p), None)
UNDER_CI = bool(os.environ.get("CI"))


def _missing(reason: str):
    """A failure under CI (``.ci/run`` installs what the report tests need, so its absence is a broken install, not
    a pass) and a skip elsewhere."""
    (pytest.fail if UNDER_CI else pytest.skip)(reason)


def chromium() -> str:
    """Chromium's path, or :func:`_missing`."""
    if CHROMIUM is None:
        _missing("no Chromium here (.ci/run installs Debian's chromium package)")
    return CHROMIUM


def playwright():
    """Playwright's ``sync_playwright``, or :func:`_missing`."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("no playwright here (a test dependency: pip install -e '.[dev]')")
    return sync_playwright


FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--virtual-time-budget=20000"]


def page_health(page: Path) -> tuple[dict, str, str]:
    """(the body's data-* attributes, the DOM, Chromium's log) of ``page`` once its script has run."""
    dom = subprocess.run(
        [chromium(), *FLAGS, "--enable-logging=stderr", "--v=0", "--dump-dom", Path(page).resolve().as_uri()],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert dom.returncode == 0, dom.stderr[-2000:]
    body = re.search(r"<body([^>]*)>", dom.stdout).group(1)
    return dict(re.findall(r'data-([a-z]+)="([^"]*)"', body)), dom.stdout, dom.stderr


def assert_healthy(page: Path, images: int) -> None:
    """``page`` loads every one of its (at least ``images``) images and runs without a script error."""
    attrs, dom, log = page_health(page)
    assert attrs.get("ready") == "1" and attrs.get("errors") == "0", attrs
    count = len(re.findall(r"<img ", dom))
    assert count >= images and attrs.get("images") == str(count)
    assert "Uncaught" not in log and not re.search(r"CONSOLE\(\d+\)].*[Ee]rror", log)

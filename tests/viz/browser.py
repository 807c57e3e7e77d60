"""Headless Chromium for the browser tests: the system's Chromium (Debian's `chromium`,
installed by the Makefile's `browser` target) driven by Playwright, with every request
that is not to this machine refused and recorded; and what a screenshot holds."""

from __future__ import annotations

import io
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlparse

import numpy as np

#: Where Debian's package puts it.
CHROMIUM = Path("/usr/bin/chromium")
#: Software WebGL (SwiftShader) for the rerun viewer, no GPU; no background connections
#: (this machine's network refuses them, and nothing may be fetched at run time).
ARGS = ("--headless", "--no-sandbox", "--disable-gpu-sandbox", "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader", "--disable-quic", "--no-first-run", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--disable-default-apps", "--mute-audio")
LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")


def missing_reason() -> str | None:
    """Why the browser tests cannot run here, or None."""
    if not CHROMIUM.exists():
        return f"no Chromium at {CHROMIUM} (`make browser` installs Debian's chromium as root)"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "the playwright package is not installed (pip install -e '.[test]')"
    return None


@dataclass
class Browser:
    """A Chromium page plus the requests it was refused (anything not on this machine)."""

    page: object
    refused: list[str]
    console: list[str]


@contextmanager
def chromium(width: int = 1280, height: int = 800) -> Iterator[Browser]:
    """One page in a fresh profile; requests off this machine are aborted and listed."""
    from playwright.sync_api import sync_playwright

    profile = tempfile.mkdtemp(prefix="handover-sim-chromium-")
    try:
        with sync_playwright() as p:
            context = p.chromium.launch_persistent_context(
                profile, executable_path=str(CHROMIUM), args=list(ARGS), headless=True,
                viewport={"width": width, "height": height})
            try:
                refused: list[str] = []
                console: list[str] = []

                def route(route):
                    url = route.request.url
                    parsed = urlparse(url)
                    if parsed.scheme in ("data", "blob", "file") or parsed.hostname in LOCAL_HOSTS:
                        route.continue_()
                    else:
                        refused.append(url)
                        route.abort()

                context.route("**/*", route)
                page = context.pages[0] if context.pages else context.new_page()
                page.on("console", lambda m: console.append(m.text) if m.type in ("error", "warning") else None)
                yield Browser(page, refused, console)
            finally:
                context.close()
    finally:
        shutil.rmtree(profile, ignore_errors=True)


@dataclass(frozen=True)
class Picture:
    """What a screenshot holds: the share of pixels off its background colour and how
    many distinct colours it has."""

    content: float
    colours: int

    def __str__(self) -> str:
        return f"{100 * self.content:.1f} % content, {self.colours} colours"


def picture(png: bytes) -> Picture:
    from PIL import Image

    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 3).astype(np.int32)
    colours, counts = np.unique(pixels, axis=0, return_counts=True)
    background = colours[counts.argmax()]
    off = np.abs(pixels - background).sum(axis=1) > 24
    return Picture(float(off.mean()), int(len(colours)))

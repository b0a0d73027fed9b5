"""Headless Chromium on the console page, through Playwright's Python package (tests, benchmarks, the README's picture).

``playwright install`` downloads browsers from a CDN; here the browser is the
system's Chromium (Debian's ``chromium`` package, which the set-up installs) passed
as ``executable_path``. Without a GPU, Chromium draws WebGL in software
(SwiftShader), which costs CPU time the same machine's session then lacks.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from typetele.errors import TypeteleError

CHROMIUM_ARGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run")
CANDIDATES = ("/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome")


def chromium_path() -> str:
    """The system Chromium (``$TYPETELE_CHROMIUM`` first); raises when there is none."""
    for candidate in (os.environ.get("TYPETELE_CHROMIUM"), *CANDIDATES, shutil.which("chromium")):
        if candidate and Path(candidate).is_file():
            return candidate
    raise TypeteleError("no Chromium found: apt-get install chromium (or set TYPETELE_CHROMIUM to its path)")


@contextlib.contextmanager
def console_page(url: str, *, width: int = 1280, height: int = 800, timeout_s: float = 180.0) -> Iterator[Any]:
    """A Playwright page on the console at ``url``, once its e-stop button shows; closed afterwards."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as exc:
        raise TypeteleError("driving a browser needs Playwright: pip install playwright") from exc
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=chromium_path(), headless=True, args=list(CHROMIUM_ARGS))
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            page.set_default_timeout(timeout_s * 1000)
            response = page.goto(url)
            if response is None or response.status != 200:
                raise TypeteleError(f"the console answered {None if response is None else response.status} at {url}")
            page.get_by_role("button", name="E-STOP").wait_for()
            yield page
        finally:
            browser.close()


def dismiss_notices(page: Any) -> None:
    """Close viser's toasts (e.g. 'Software WebGL rendering detected') so they do not cover the scene."""
    with contextlib.suppress(Exception):  # a click in the page itself: a busy page keeps Playwright's clicks waiting
        page.evaluate("document.querySelectorAll(\"[class*='Notification-root'] button\").forEach(b => b.click())")
        page.locator("[class*='Notification-root']").first.wait_for(state="detached", timeout=10_000)

"""The operator console in a real browser: Debian's Chromium, headless, driven by Playwright's Python package.

The session is a real live session on the simulated robot; the page is viser's own
client served through the token gate. A machine without Chromium or Playwright
skips (the set-up installs both).
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from typetele.teleop.live import LiveConfig, prepare, run_live

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def running():
    pytest.importorskip("playwright")
    from typetele.errors import TypeteleError
    from typetele.viewer.browser import chromium_path

    try:
        chromium_path()
    except TypeteleError as exc:
        pytest.skip(str(exc))
    box: dict = {}
    ready = threading.Event()

    def on_start(session, console):
        box["session"], box["console"] = session, console
        ready.set()

    prepared = prepare(LiveConfig(console_port=0, width=320, height=240))
    thread = threading.Thread(target=lambda: box.setdefault("summary", run_live(
        prepared, log=lambda text: None, on_start=on_start)), daemon=True)
    thread.start()
    assert ready.wait(180), "the session did not start"
    yield box
    box["session"].request_end("test teardown")
    thread.join(60)


def _until(condition, timeout_s=60.0):
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def test_the_page_switches_a_type_stops_the_arms_and_makes_a_screenshot(running, tmp_path):
    from typetele.viewer.browser import console_page, dismiss_notices, screenshot

    session, console = running["session"], running["console"]
    assert console.ranking_final.wait(120), "the buttons got their final labels"
    assert _until(lambda: all(t in session.library for t in console.page().get("left.buttons", ["-"])))
    with console_page(console.url, width=1024, height=640) as page:
        assert _until(lambda: console.clients >= 1), "the page's WebSocket came through the gate"
        choice = console.page()["left.buttons"][0]
        assert session.types()["left"] != choice
        # the left hand's panel comes first; force: software WebGL keeps the page busy, so skip the wait for
        # "stable" (a real mouse click at the button all the same)
        button = page.get_by_role("button", name=choice, exact=True).first
        switched = False
        for _ in range(3):  # under load a forced click can land before the page's handlers are bound
            button.click(force=True)
            if switched := _until(lambda: session.types()["left"] == choice, timeout_s=20.0):
                break
        assert switched, "the click switched the mapped type"
        assert session.mappers["left"].type_id == choice

        arms = session.rig.arms
        moving = _until(lambda: any(np.any(arm._twist) for arm in arms.values()))
        assert moving, f"the arms were moving: {session.health()}"
        page.get_by_role("button", name="E-STOP").click(force=True)
        assert _until(lambda: session.estop.engaged)
        assert _until(lambda: all(not np.any(arm._twist) for arm in arms.values())), "zero twist to both arms"
        live = console.live
        dofs = np.concatenate([a._dofadr for a in arms.values()])
        assert _until(lambda: np.abs(live.data.qvel[dofs]).max() < 0.05), "the arms came to rest"

        dismiss_notices(page)
        path = screenshot(page, tmp_path / "console.png")
    from PIL import Image

    image = np.asarray(Image.open(path).convert("RGB"))
    assert image.shape == (640, 1024, 3)
    assert image.std() > 10, "a picture, not a blank page"


def test_the_page_without_the_token_is_refused(running):
    from playwright.sync_api import sync_playwright

    from typetele.viewer.browser import CHROMIUM_ARGS, chromium_path

    console = running["console"]
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=chromium_path(), headless=True, args=list(CHROMIUM_ARGS))
        try:
            page = browser.new_page()
            assert page.goto(console.url.split("?")[0]).status == 403
            assert page.goto(console.url.replace("token=", "token=x")).status == 403
            assert "token" in page.content()
        finally:
            browser.close()

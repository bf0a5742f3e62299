"""End to end in Debian's Chromium (DESIGN §3 "Browser tests"): the page loads, shows the 3D
canvas and both camera images, and the keyboard on the tilt slider and the marks dropdown
reach the server's loop. Waits on conditions, never on sleeps; SwiftShader WebGL is slow,
so the timeouts are generous.

Skipped when Chromium or Playwright is missing, except under CI (env CI set): then it fails.
"""

from __future__ import annotations

import os
import shutil
import time
from collections.abc import Callable

import pytest

from vsdemo.params import Params

# One list of Chromium flags (DESIGN §3) for this test and the screenshot script.
from vsdemo.web.screenshot import ARGS, CHROMIUM


def _require_browser() -> None:
    missing = []
    if not (os.path.exists(CHROMIUM) or shutil.which("chromium")):
        missing.append(f"Chromium ({CHROMIUM}; apt-get install -y chromium)")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing.append("the playwright Python package (pip install playwright)")
    if missing:
        reason = "browser test needs " + " and ".join(missing)
        if os.environ.get("CI"):
            pytest.fail(reason + " (CI is set, so this is a failure, not a skip)")
        pytest.skip(reason)


def wait_until(pred: Callable[[], bool], timeout: float, what: str) -> None:
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if pred():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


@pytest.fixture
def app():
    from vsdemo.loop import ServoLoop
    from vsdemo.web import WebApp

    loop = ServoLoop("dual_arm", Params(camera="analytic", marks=5, tilt_deg=8.0))
    loop.start()
    web = WebApp(loop, port=0)
    try:
        yield web
    finally:
        loop.stop()
        web.close()


def test_page_controls_reach_the_loop(app, tmp_path):
    _require_browser()
    from playwright.sync_api import expect, sync_playwright

    loop, session = app.loop, app.session
    with sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(
            str(tmp_path / "chromium-profile"),  # a fresh user-data-dir
            executable_path=CHROMIUM,
            args=ARGS,
            viewport={"width": 1280, "height": 800},
        )
        try:
            page = ctx.new_page()
            page.set_default_timeout(60_000)
            page.goto(app.url)

            # The 3D canvas and both camera images (JPEG blobs from the image handles).
            expect(page.locator("canvas").first).to_be_visible(timeout=90_000)
            images = page.locator("img[src^='blob:']")
            expect(images).to_have_count(2, timeout=60_000)
            beta = page.locator("[data-testid='beta']")
            expect(beta).to_be_visible(timeout=60_000)
            wait_until(lambda: len(app.server.get_clients()) >= 1, 30, "the page to connect")

            # Tilt: keyboard on the slider thumb, 20 × 0.05° down.
            tilt_uuid = session.controls["tilt_deg"].handle._impl.uuid
            thumb = page.locator(f"[id='{tilt_uuid}'] [role='slider']")
            expect(thumb).to_have_attribute("aria-valuenow", "8", timeout=30_000)
            beta_before = beta.inner_text()
            thumb.focus()
            for _ in range(20):
                thumb.press("ArrowLeft")
            wait_until(lambda: abs(loop.params.tilt_deg - 7.0) < 1e-9, 30, "tilt 7° in the loop")
            # The arm servoes to the new goal; β_min(J) on the page changes with it.
            expect(beta).not_to_have_text(beta_before, timeout=60_000)

            # Marks: the dropdown, 5 → 4.
            marks_uuid = session.controls["marks"].handle._impl.uuid
            page.locator(f"[id='{marks_uuid}']").click()
            page.get_by_role("option", name="4", exact=True).click()
            wait_until(lambda: loop.params.marks == 4, 30, "4 marks in the loop")

            page.screenshot(path=str(tmp_path / "browser.png"))
            assert (tmp_path / "browser.png").stat().st_size > 10_000
        finally:
            ctx.close()

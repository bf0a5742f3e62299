"""Regenerate ``assets/screenshot.png``: the running app in headless Chromium, 1280×800.

``python -m vsdemo.web.screenshot [assets/screenshot.png] [--marks 5] [--tab Control]``

Starts a loop and the app on an ephemeral port, opens the page with Debian's Chromium
(DESIGN §3 flags), waits for the camera images and a few seconds of servoing, closes
viser's "software WebGL" notice and saves the page.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def capture(
    out: Path,
    *,
    marks: int = 5,
    camera: str = "analytic",
    tab: str = "Control",
    settle_s: float = 4.0,
    step: bool = True,
    size: tuple[int, int] = (1280, 800),
) -> Path:
    from playwright.sync_api import expect, sync_playwright

    from ..loop import ServoLoop
    from ..params import Params
    from .server import WebApp

    loop = ServoLoop("dual_arm", Params(camera=camera, marks=marks))
    loop.start()
    app = WebApp(loop, port=0)
    try:
        with tempfile.TemporaryDirectory() as profile, sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(
                profile,
                executable_path=CHROMIUM,
                args=ARGS,
                viewport={"width": size[0], "height": size[1]},
            )
            page = ctx.new_page()
            page.set_default_timeout(90_000)
            page.goto(app.url)
            expect(page.locator("img[src^='blob:']")).to_have_count(2)
            notice = page.locator("#webgl-software-rendering .mantine-Notification-closeButton")
            if notice.count():
                notice.click()
            if tab != "Control":
                page.get_by_role("tab", name=tab).click()
            if step:
                time.sleep(1.0)  # let the page settle into its frame rate first
                loop.trigger("vertical-step")
                t_end = time.monotonic() + 10.0
                while time.monotonic() < t_end:  # wait for the step to be under way
                    snap = loop.snapshot()
                    if snap is not None and snap.position_error_norm_mm > 20.0:
                        break
                    time.sleep(0.02)
            time.sleep(settle_s)  # a picture of motion: a fixed delay by intent, not a test
            out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(out))
            ctx.close()
    finally:
        loop.stop()
        app.close()
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", nargs="?", default="assets/screenshot.png", type=Path)
    ap.add_argument("--marks", type=int, default=5, choices=(3, 4, 5))
    ap.add_argument("--camera", default="analytic", choices=("analytic", "rendered"))
    ap.add_argument("--tab", default="Control", choices=("Control", "Plots", "Guide"))
    ap.add_argument("--settle", type=float, default=4.0, help="seconds after the step")
    args = ap.parse_args(argv)
    path = capture(
        args.out, marks=args.marks, camera=args.camera, tab=args.tab, settle_s=args.settle
    )
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())

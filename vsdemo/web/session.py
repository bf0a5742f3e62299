"""One UI session: a loop, the GUI and 3D handles that show it, and the sync between them.

Data flows one way through here (DESIGN §2): ``tick`` reads ``loop.snapshot()`` and pushes
images, poses, readouts and plots; GUI callbacks only ever call ``loop.set``,
``loop.trigger``, ``loop.reset``, ``loop.pause`` and ``loop.resume``.

Today one Session serves every client (it is built on ``server.gui`` / ``server.scene``). It
holds no global state, so a later version can build one per ``ClientHandle`` instead.

Feedback guard: assigning ``handle.value`` from Python fires ``on_update`` synchronously
with ``client_id=None`` (viser 1.1.1). Callbacks ignore such events, so readouts and
snap-backs never travel back to the loop. Callbacks from clients run concurrently in viser's
thread pool; they read the handle's latest value under one lock, so a fast slider drag can
only ever leave the loop at the value the slider shows.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser

from .. import telemetry as tm
from ..overlay import draw_overlay, trail_from
from ..params import SPECS, ParamError, Params
from . import lessons as lessons_mod
from .panels import Control, Plots, add_controls, details_html, headline_html
from .scene3d import CAMS, Scene3D

log = logging.getLogger(__name__)

TRAIL_S = 3.0
#: The tilt grid of the β_min-vs-tilt curve: fine enough to resolve the cylinder's notches.
SWEEP_TILTS = np.round(np.arange(SPECS["tilt_deg"].lo, SPECS["tilt_deg"].hi + 1e-9, 0.1), 3)
#: Seconds the sweep's inputs (marks, distance, features) must hold before it is recomputed.
SWEEP_DEBOUNCE_S = 0.5
NOTICE_S = 6.0
PAUSE_LABEL, RESUME_LABEL = "Pause", "Resume"


@dataclass
class Rates:
    """Counters for the UI update thread (what the README quotes)."""

    ticks: int = 0
    images: int = 0


class Session:
    """The GUI + 3D scene for one loop, and their two-way sync."""

    def __init__(
        self,
        server: viser.ViserServer,
        loop: Any,
        *,
        sweep: Callable[..., np.ndarray] | None = None,
        image_scale: float = 1.0,
        use_mjviser: bool = True,
    ) -> None:
        self.server = server
        self.loop = loop
        self.image_scale = image_scale
        self._set_lock = threading.Lock()
        self._notice: tuple[str, float] | None = None
        self._sweep_fn = sweep
        self._sweep_pool = cf.ThreadPoolExecutor(1, thread_name_prefix="vsdemo-sweep")
        self._sweep_key: tuple | None = None
        self._sweep_seen: tuple[tuple | None, float] = (None, 0.0)
        self._sweep_future: cf.Future | None = None
        self._sweep_future_key: tuple | None = None
        self._last_snap: tm.Telemetry | None = None
        self._last_html = ("", "")
        self._marked_tilt: float | None = None
        self.rates = Rates()

        params: Params = loop.params
        self._shown = params  # what the GUI last showed of the loop's parameters
        model = loop.model
        self._elbow_adr = self._joint_adr(model, "cam_j2")

        gui = server.gui
        server.gui.configure_theme(
            control_width="large", show_share_button=False, brand_color=(29, 53, 87)
        )
        server.gui.set_panel_label("vsdemo · visual servoing")

        # ---- Cameras panel (left): both images and the big readout, always in view.
        self.cameras_panel = gui.add_panel()
        with self.cameras_panel.add_tab("Cameras", viser.Icon.CAMERA):
            self.headline = gui.add_html(headline_html(None))
            blank = np.full((240, 320, 3), 60, np.uint8)
            self.images = {
                cam: gui.add_image(blank, format="jpeg", jpeg_quality=80) for cam in CAMS
            }
            self.details = gui.add_html(details_html(None))
        self.cameras_panel.dock_left()
        self.cameras_panel.set_width(330)

        # ---- Main panel (right): tabs Control / Plots / Guide.
        tabs = gui.add_tab_group()
        with tabs.add_tab("Control", viser.Icon.ADJUSTMENTS):
            self.buttons = self._add_buttons(gui)
            self.controls: dict[str, Control] = add_controls(gui, params)
        with tabs.add_tab("Plots", viser.Icon.CHART_LINE):
            self.plots = Plots(gui, marks=params.marks)
        with tabs.add_tab("Guide", viser.Icon.SCHOOL):
            self.lesson_buttons = self._add_lessons(gui, params.distance_m)
        gui.main_panel.dock_right()
        gui.main_panel.set_width(390)
        self.tabs = tabs

        for name, control in self.controls.items():
            control.handle.on_update(self._control_callback(name))

        self.scene = Scene3D(
            server,
            model,
            marks=params.marks,
            image_shape=(240, 320),
            use_mjviser=use_mjviser,
        )

    # ------------------------------------------------------------------ building
    @staticmethod
    def _joint_adr(model: Any, name: str) -> int | None:
        try:
            return int(model.jnt_qposadr[model.joint(name).id])
        except (KeyError, AttributeError):
            return None

    def _add_buttons(self, gui: viser.GuiApi) -> dict[str, Any]:
        b = {
            "vertical-step": gui.add_button(
                "Vertical step 120 mm (paper)",
                icon=viser.Icon.ARROW_BIG_UP,
                hint="The object arm raises the plate 120 mm (Figs. 5–10).",
            ),
            "rotation-step": gui.add_button(
                "Rotation step", icon=viser.Icon.ROTATE, hint="The plate turns about the vertical."
            ),
            "reset": gui.add_button(
                "Reset", icon=viser.Icon.REFRESH, color="gray", hint="Back to the goal at t = 0."
            ),
            "pause": gui.add_button(PAUSE_LABEL, icon=viser.Icon.PLAYER_PAUSE, color="gray"),
        }
        for kind in ("vertical-step", "rotation-step"):
            b[kind].on_click(self._guarded(lambda _e, k=kind: self.loop.trigger(k)))
        b["reset"].on_click(self._guarded(lambda _e: self.loop.reset()))
        b["pause"].on_click(self._guarded(lambda _e: self.toggle_pause()))
        return b

    def _add_lessons(self, gui: viser.GuiApi, distance_m: float) -> list[Any]:
        gui.add_markdown(
            "Four short experiments. Each *Set up* button sets the parameters it needs and "
            "resets the loop; then follow **Do** and look for **Watch**."
        )
        buttons = []
        for i, lesson in enumerate(lessons_mod.lessons(distance_m)):
            with gui.add_folder(lesson.title, expand_by_default=i == 0):
                gui.add_markdown(lesson.markdown.strip())
                btn = gui.add_button(f"Set up: {lesson.title.split('·')[1].strip()}")
                btn.on_click(self._guarded(lambda _e, les=lesson: self.start_lesson(les)))
                buttons.append(btn)
        return buttons

    # ------------------------------------------------------------------ callbacks
    def _guarded(self, fn: Callable[[Any], None]) -> Callable[[Any], None]:
        """A click callback that reports exceptions in the status instead of losing them."""

        def wrapped(event: Any) -> None:
            try:
                fn(event)
            except Exception as exc:  # shown to the user, the app keeps running
                log.exception("GUI action failed")
                self.notify(f"{type(exc).__name__}: {exc}")

        return wrapped

    def _control_callback(self, name: str) -> Callable[[Any], None]:
        def on_update(event: Any) -> None:
            if event.client_id is None:  # our own assignment: never send it back
                return
            self.apply(name)

        return self._guarded(on_update)

    def apply(self, name: str, raw: Any = None) -> Params:
        """Send one control's value (``raw``, or the handle's latest) through ``loop.set``.

        The loop validates and clamps. An out-of-range value is clamped and the widget snaps
        to the clamped value; garbage is refused (ParamError), reported in the status, and the
        widget snaps back to the loop's value. Returns the loop's parameters afterwards.
        """
        control = self.controls[name]
        with self._set_lock:
            value = control.from_widget(control.handle.value if raw is None else raw)
            try:
                params = self.loop.set(**{name: value})
            except ParamError as exc:
                self.notify(f"rejected: {exc}")
                params = self.loop.params
            else:
                got = getattr(params, name)
                if not _same(got, value):
                    self.notify(f"{control.spec.label} clamped to {got}")
            self._show(params, force=(name,))  # snap this widget to what the loop took
            return params

    def apply_params(self, **changes: Any) -> Params:
        """Several parameters at once through ``loop.set`` (lessons, scripts, tests)."""
        with self._set_lock:
            params = self.loop.set(**changes)
            self._show(params, force=tuple(changes))
            return params

    def _show(self, params: Params, force: tuple[str, ...] = ()) -> None:
        """Make the widgets show ``params`` (caller holds the set lock).

        Only widgets whose loop value changed since the last show, plus ``force``, are
        written: rewriting the others could overwrite a client's newer value whose callback
        has not run yet, and that change would be lost.
        """
        for name, control in self.controls.items():
            if name in force or getattr(params, name) != getattr(self._shown, name):
                control.show(getattr(params, name))
        self._shown = params

    def notify(self, text: str) -> None:
        self._notice = (text, time.perf_counter())

    def toggle_pause(self) -> None:
        if self.loop.paused:
            self.loop.resume()
        else:
            self.loop.pause()
        self._sync_pause()

    def start_lesson(self, lesson: lessons_mod.Lesson) -> None:
        self.apply_params(**lesson.setup)
        self.loop.reset()
        self.loop.resume()
        if lesson.trigger:
            self.loop.trigger(lesson.trigger)
        self.notify(f"lesson set up: {lesson.title}")

    # ------------------------------------------------------------------ the UI tick
    def _sync_pause(self) -> None:
        btn = self.buttons["pause"]
        paused = bool(self.loop.paused)
        label = RESUME_LABEL if paused else PAUSE_LABEL
        if btn.label != label:
            btn.label = label
            btn.icon = viser.Icon.PLAYER_PLAY if paused else viser.Icon.PLAYER_PAUSE

    def _sync_params(self) -> None:
        """Widgets follow parameter changes that did not come from them (other code)."""
        with self._set_lock:
            params = self.loop.params
            if params != self._shown:
                self._show(params)

    def notice(self) -> str | None:
        if self._notice and time.perf_counter() - self._notice[1] < NOTICE_S:
            return self._notice[0]
        return None

    def elbow_deg(self, snap: tm.Telemetry) -> float | None:
        if self._elbow_adr is None or self._elbow_adr >= len(snap.q):
            return None
        return math.degrees(float(snap.q[self._elbow_adr]))

    def tick(self, k: int) -> None:
        """One UI update; ``k`` counts ticks so that slower items run every few ticks."""
        self.rates.ticks += 1
        self._sync_params()
        self._sync_pause()
        snap = self.loop.snapshot()
        if snap is None:
            return
        new = snap is not self._last_snap
        self._last_snap = snap
        if new:
            self._push_frame(snap, frustum_images=(k % 2 == 0))
        if k % 2 == 0:
            head = headline_html(snap, self.notice())
            details = details_html(snap, elbow_deg=self.elbow_deg(snap))
            if head != self._last_html[0]:
                self.headline.content = head
            if details != self._last_html[1]:
                self.details.content = details
            self._last_html = (head, details)
        if k % 5 == 0 and new:
            with self.server.atomic():  # series and data of a re-shaped plot land together
                self.plots.update_history(self.loop.history(20.0))
        self._update_sweep(snap.params)

    def _push_frame(self, snap: tm.Telemetry, frustum_images: bool) -> None:
        n = snap.params.marks
        history = self.loop.history(TRAIL_S)
        used = {"both": CAMS, "left": ("left",), "right": ("right",)}.get(
            snap.params.features, CAMS
        )
        shown: dict[str, np.ndarray] = {}
        for cam in CAMS:
            img = snap.images.get(cam)
            if img is None:
                continue
            trail = trail_from([s.xi[cam] for s in history], n)
            shown[cam] = draw_overlay(
                img,
                snap.xi[cam],
                snap.xi_d[cam],
                snap.visible.get(cam),
                trail,
                title=cam,
                used=cam in used,
                scale=self.image_scale,
            )
        with self.server.atomic():
            for cam, img in shown.items():
                self.images[cam].image = img
            self.scene.update_pose(snap)
            if frustum_images:
                self.scene.update_images(shown)
        if shown:
            self.rates.images += 1

    # ------------------------------------------------------------------ tilt sweep
    def _update_sweep(self, params: Params) -> None:
        if self._sweep_fn is None:
            return
        key = (int(params.marks), round(float(params.distance_m), 3), str(params.features))
        # Debounce: a sweep costs ~0.2 s of CPU, so wait until the key has held for a moment
        # (a client changing marks or distance many times a second must not starve the loop).
        now = time.monotonic()
        if key != self._sweep_seen[0]:
            self._sweep_seen = (key, now)
        settled = now - self._sweep_seen[1] >= SWEEP_DEBOUNCE_S
        if key != self._sweep_key and self._sweep_future is None and settled:
            self._sweep_key = key
            self._sweep_future_key = key
            self.plots.sweep_pending(key)
            self._sweep_future = self._sweep_pool.submit(
                self._sweep_fn, self.loop, key[0], key[1], SWEEP_TILTS, key[2]
            )
        fut = self._sweep_future
        if fut is not None and fut.done():
            self._sweep_future = None
            try:
                beta_J, beta_L = fut.result()
            except Exception as exc:
                log.exception("tilt sweep failed")
                self.notify(f"tilt sweep failed: {exc}")
                self.plots.sweep.title = "β_min at the goal vs tilt: failed (see the log)"
            else:
                assert self._sweep_future_key is not None
                with self.server.atomic():
                    self.plots.set_sweep(SWEEP_TILTS, beta_J, beta_L, self._sweep_future_key)
                    self.plots.mark_tilt(float(params.tilt_deg))
                self._marked_tilt = float(params.tilt_deg)
        tilt = float(params.tilt_deg)
        if self._marked_tilt != tilt and self._sweep_future is None:
            self.plots.mark_tilt(tilt)
            self._marked_tilt = tilt

    def close(self) -> None:
        self._sweep_pool.shutdown(wait=False, cancel_futures=True)


def _same(a: Any, b: Any) -> bool:
    try:
        return a == b or (isinstance(a, float) and math.isclose(a, float(b), abs_tol=1e-12))
    except (TypeError, ValueError):
        return False

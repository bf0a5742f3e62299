"""The servo loop (DESIGN §1): image → marks → depth → J (eqs. 5–6) → law (eqs. 15–16) → plant.

One ``ServoLoop`` runs synchronously (``step``) for tests and the CLI, or in a background
thread (``start``) for the web app, never both at once. Parameter changes and events are
queued and applied between iterations; readers only ever get immutable ``Telemetry``.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import telemetry as tm
from .camera import in_view, project
from .control import gain_matrix, get_law, saturate
from .detect import detect_marks
from .features import beta_min, distance_to_cylinder, singular_cylinder
from .goal import DesiredView, cams_for, desired_view, stacked_jacobian
from .kinematics import CAMERAS
from .marks import mark_radii, plate_marks
from .params import Params, default_gain, updated
from .plant import MOTIONS, Plant
from .stereo import stereo_depths
from .telemetry import Pose, Telemetry

__all__ = ["DesiredView", "ServoLoop", "cams_for", "desired_view", "stacked_jacobian"]

log = logging.getLogger(__name__)

Array = NDArray[np.float64]
#: J counts as near singular below this β_min (normalised units), i.e. ER above 10⁴: a
#: 0.1 px image error could then mean a joint error of several radians or metres.
NEAR_SINGULAR_BETA = 1e-4
#: Image RMS error (px per mark) under which the loop reports "converged".
CONVERGED_PX = 0.5
HISTORY_S = 20.0
NOTICE_S = 3.0  #: how long a one-off notice stays in the status message


@dataclass(frozen=True)
class Measurement:
    """What the cameras saw at one instant: marks (NaN if missing), and the arm's joints then."""

    xi: dict[str, Array]
    visible: dict[str, NDArray[np.bool_]]
    q: Array


class ServoLoop:
    """The closed loop on a MuJoCo plant. Its public methods may be called from any thread."""

    def __init__(
        self,
        scene: str = "dual_arm",
        params: Params | None = None,
        *,
        width: int = 320,
        height: int = 240,
        seed: int = 0,
        images: bool = True,
    ) -> None:
        self.plant = Plant(scene, width=width, height=height)
        #: Analytic mode draws images only when someone looks at them (not headless runs).
        self.images = images
        self.model = self.plant.model
        self.scene_path = self.plant.scene_path
        self._params = params or Params()
        self._seed = seed
        self._cylinder = singular_cylinder(plate_marks(3))  # in the plate frame
        self._lock = threading.Lock()
        self._pending: dict[str, Any] = {}
        self._events: collections.deque[str] = collections.deque()
        self._paused = False
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._snapshot: Telemetry | None = None
        self._history: collections.deque[Telemetry] = collections.deque()
        self._error: str | None = None
        self._notice = ("", 0.0)
        self._K_cache: tuple[Any, Any] = (None, None)
        self._reset()

    # ----------------------------------------------------------------- public API
    @property
    def params(self) -> Params:
        """The parameters as they will be at the next iteration."""
        with self._lock:
            return updated(self._params, **self._pending) if self._pending else self._params

    @property
    def view(self) -> DesiredView:
        """The current goal: ξ_d, J_d and where the camera should be."""
        return self._view

    @property
    def paused(self) -> bool:
        return self._paused

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def set(self, **changes: Any) -> Params:
        """Queue parameter changes; they are validated and clamped now, applied next iteration.

        Raises ``ParamError`` (a ValueError) for unknown names or values that are not numbers
        or not among the choices; nothing is stored then. A law change without a gain resets
        K to that law's default.
        """
        with self._lock:
            merged = {**self._pending, **changes}
            if "law" in changes and "gain" not in changes:
                law = updated(self._params, law=changes["law"]).law
                merged["gain"] = default_gain(law)
            new = updated(self._params, **merged)  # raises before anything is stored
            self._pending = {k: getattr(new, k) for k in merged}
        return new

    def trigger(self, kind: str) -> None:
        """Start a scripted object motion: "vertical-step" or "rotation-step"."""
        if kind not in MOTIONS:
            raise ValueError(f"unknown motion {kind!r}; choose one of {', '.join(MOTIONS)}")
        with self._lock:
            self._events.append(kind)

    def reset(self) -> None:
        """Back to the desired pose at t = 0; clears an error."""
        with self._lock:
            self._events.append("reset")

    def pause(self) -> None:
        self._paused = True

    def resume(self) -> None:
        self._paused = False

    def snapshot(self) -> Telemetry | None:
        """The latest telemetry (immutable)."""
        return self._snapshot

    def history(self, seconds: float = HISTORY_S) -> list[Telemetry]:
        """Recent snapshots, oldest first, without images."""
        with self._lock:
            items = list(self._history)
        if not items:
            return []
        t_end = items[-1].t
        return [s for s in items if s.t >= t_end - seconds]

    def start(self, realtime: bool = True) -> None:
        """Run in a background thread, which also owns the renderer (EGL rule)."""
        if self.running:
            return
        self._stop.clear()
        self._thread = threading.Thread(
            target=self._run, args=(realtime,), name="vsdemo-loop", daemon=True
        )
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        """Stop the thread, which closes its renderer; without a thread, close it here."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            if self._thread.is_alive():
                log.warning("servo loop thread did not stop within %.1f s", timeout)
                return  # keep the handle: start() must not launch a second thread
            self._thread = None
        else:
            self.plant.close()

    def step(self) -> Telemetry:
        """One iteration, synchronously. Exceptions propagate (the thread catches them)."""
        if self.running:
            raise RuntimeError("step() while the loop thread runs; stop() it first")
        self._apply_pending()
        snap = self._iterate()
        self._publish(snap)
        return snap

    # ----------------------------------------------------------------- thread
    def _run(self, realtime: bool) -> None:
        wall0, sim0 = time.perf_counter(), self.plant.time
        try:
            while not self._stop.is_set():
                try:
                    self._apply_pending()
                    if self._paused or self._error is not None:
                        self._publish_status(tm.ERROR if self._error else tm.PAUSED)
                        time.sleep(0.05)
                        wall0, sim0 = time.perf_counter(), self.plant.time
                        continue
                    self._publish(self._iterate())
                except Exception as exc:  # shown in the UI; the app stays up
                    log.exception("servo loop error")
                    self._error = f"{type(exc).__name__}: {exc}"
                    continue
                if realtime:
                    ahead = (self.plant.time - sim0) - (time.perf_counter() - wall0)
                    if ahead > 0:
                        self._stop.wait(ahead)
                    elif ahead < -0.5:  # fell behind: do not try to catch up
                        wall0, sim0 = time.perf_counter(), self.plant.time
        finally:
            self.plant.close()

    # ----------------------------------------------------------------- changes
    def _apply_pending(self) -> None:
        with self._lock:
            changes, self._pending = self._pending, {}
            events = list(self._events)
            self._events.clear()
        if changes:
            old = self._params
            self._params = updated(old, **changes)
            self._reconfigure(old)
        for event in events:
            if event == "reset":
                self._reset()
            else:
                self._start_motion(event)

    def _start_motion(self, kind: str) -> None:
        plant = self.plant
        if not plant.motion_done:
            self._say(f"{kind} ignored: the plate is still moving")
            return
        try:
            plant.start_motion(kind)
        except ValueError:  # pressed again: the stroke is used up, so step back
            try:
                plant.start_motion(kind, reverse=True)
            except ValueError as exc:
                self._say(str(exc))

    def _reconfigure(self, old: Params) -> None:
        p = self._params
        if p.marks != old.marks:
            self.plant.set_layout(p.marks)
            self._delayed = None
        goal = ("marks", "tilt_deg", "distance_m", "features")
        if any(getattr(p, k) != getattr(old, k) for k in goal):
            # A new desired view: ξ_d and J_d are recomputed for the plate where it is now.
            view = desired_view(self.plant, self.plant.q, p)
            if view.reachable or p.marks != old.marks or p.features != old.features:
                self._view = view
            else:  # the arm cannot get there: keep the goal, and say so in the parameters too
                self._params = replace(p, tilt_deg=old.tilt_deg, distance_m=old.distance_m)
                self._say(
                    f"tilt {p.tilt_deg:.2f}° at {p.distance_m:.2f} m is out of the arm's reach; "
                    f"kept {old.tilt_deg:.2f}° at {old.distance_m:.2f} m"
                )

    def _reset(self) -> None:
        p = self._params
        plant = self.plant
        plant.start_motion(None)
        plant.reset(plant.q_nominal, time=0.0)
        plant.set_layout(p.marks)
        self._view = desired_view(plant, plant.q, p)
        plant.reset(self._view.q_d, time=0.0)
        self._rng = np.random.default_rng(self._seed)
        self._delayed: Measurement | None = None
        self._iteration = 0
        self._error = None
        self._notice = ("", 0.0)
        self._wall_t: collections.deque[float] = collections.deque(maxlen=30)
        self._wall_start = time.perf_counter()
        with self._lock:
            self._history.clear()

    def _gain(self, view: DesiredView, p: Params) -> Array | float:
        """K for the law: the constant matrix of ``gain_matrix`` for the transpose laws."""
        if not p.law.startswith("transpose"):
            return p.gain
        key = (id(view), p.gain)
        if self._K_cache[0] != key:  # constant while the goal and k are
            self._K_cache = (key, gain_matrix(view.J_d, p.gain))
        return self._K_cache[1]

    def _say(self, text: str) -> None:
        """A one-off notice for the status line."""
        log.info(text)
        self._notice = (text, self.plant.time + NOTICE_S)

    # ----------------------------------------------------------------- one iteration
    def _measure(self, n: int) -> tuple[Measurement, dict[str, NDArray[np.uint8]]]:
        """Marks in both images: detected (rendered) or projected (analytic), plus noise."""
        p, plant = self._params, self.plant
        xi: dict[str, Array] = {}
        visible: dict[str, NDArray[np.bool_]] = {}
        rendered = None
        if p.camera == "rendered":
            try:
                rendered = plant.render()
            except Exception as exc:  # no GL here: keep teaching with the analytic camera
                log.warning("rendering failed, switching to the analytic camera: %s", exc)
                self._params = p = replace(p, camera="analytic")
                self._say(f"rendering unavailable ({type(exc).__name__}: {exc}); analytic camera")
        if rendered is not None:
            images = dict(zip(CAMERAS, rendered, strict=True))
            for cam in CAMERAS:
                xi[cam], visible[cam] = detect_marks(images[cam], n)
        else:
            Z = plant.true_marks_camera(n)
            truth = {cam: project(Z[cam], plant.K) for cam in CAMERAS}
            r_px = plant.K[0, 0] * mark_radii(n)
            for cam in CAMERAS:
                # A mark counts as seen only when its whole disc is inside the image.
                margin = r_px / np.maximum(Z[cam][:, 2], 1e-3) + 1.0
                ok = in_view(truth[cam], plant.width, plant.height, margin) & (Z[cam][:, 2] > 0)
                xi[cam] = np.where(ok[:, None], truth[cam], np.nan)
                visible[cam] = ok
            images = {}
            if self.images:
                images = dict(
                    zip(CAMERAS, plant.synth_images(truth["left"], truth["right"]), strict=True)
                )
        if p.noise_px > 0:
            for cam in CAMERAS:
                xi[cam] = xi[cam] + self._rng.normal(scale=p.noise_px, size=xi[cam].shape)
        return Measurement(xi, visible, plant.q), images

    def _depths(self, m: Measurement) -> dict[str, Array]:
        """Z of every mark per camera, from the chosen source."""
        p = self._params
        if p.depth == "desired":  # the conventional method: the depth at the goal
            return self._view.Z_d
        if p.depth == "true":
            Z = self.plant.true_marks_camera(p.marks)
            return {cam: Z[cam][:, 2] for cam in CAMERAS}
        kin, K = self.plant.kin, self.plant.K
        # Triangulate with the camera poses of the instant the images were taken.
        poses = [kin.camera_pose(m.q, cam) for cam in CAMERAS]
        _, Z_l, Z_r = stereo_depths(m.xi["left"], m.xi["right"], K, K, *poses)
        return {"left": Z_l, "right": Z_r}

    def _iterate(self) -> Telemetry:
        p, plant, view = self._params, self.plant, self._view
        cams = cams_for(p.features)
        now, images = self._measure(p.marks)
        m = now
        if p.latency and self._delayed is not None:
            m = self._delayed  # the controller acts on the previous frame
        self._delayed = now

        qdot = np.zeros(len(plant.cam_idx))
        beta_J = beta_L = float("nan")
        need = CAMERAS if p.depth == "stereo" else cams
        status, message = tm.TRACKING, ""
        if not all(np.isfinite(m.xi[c]).all() for c in need):
            status = tm.MARKS_LOST
            missing = {c: int((~np.isfinite(m.xi[c]).all(axis=1)).sum()) for c in need}
            message = "holding: " + ", ".join(f"{c} misses {k}" for c, k in missing.items() if k)
        else:
            J, L = stacked_jacobian(plant, plant.q, m.xi, self._depths(m), cams)
            beta_J, beta_L = beta_min(J), beta_min(L)
            f = plant.K[0, 0]
            xi = np.concatenate([m.xi[c].reshape(-1) for c in cams]) / f
            xi_d = np.concatenate([view.xi_d[c].reshape(-1) for c in cams]) / f
            K = self._gain(view, p)
            qdot = saturate(get_law(p.law)(J, view.J_d, xi, xi_d, K), plant.velocity_limits)
            if not view.reachable:
                status, message = tm.OUT_OF_REACH, "the goal is out of the arm's reach"
            elif beta_J < NEAR_SINGULAR_BETA:
                status, message = tm.NEAR_SINGULAR, f"β_min(J) = {beta_J:.2g}: J is near singular"
        plant.step(qdot, 1.0 / p.vision_hz)
        self._iteration += 1
        return self._telemetry(m, images, qdot, beta_J, beta_L, status, message)

    # ----------------------------------------------------------------- telemetry
    def _telemetry(
        self,
        m: Measurement,
        images: dict[str, NDArray[np.uint8]],
        qdot: Array,
        beta_J: float,
        beta_L: float,
        status: str,
        message: str,
    ) -> Telemetry:
        p, plant, kin, view = self._params, self.plant, self.plant.kin, self._view
        q = plant.q
        R_wp, p_wp = kin.plate_pose(q)
        cameras = {c: Pose(*kin.camera_pose(q, c)) for c in CAMERAS}
        desired = {c: Pose(R_wp @ view.T_pc[c].R, R_wp @ view.T_pc[c].p + p_wp) for c in CAMERAS}
        # Per-mark pixel distance, RMS over the marks of the cameras used.
        d = np.concatenate(
            [np.linalg.norm(m.xi[c] - view.xi_d[c], axis=1) for c in cams_for(p.features)]
        )
        image_error = float(np.sqrt(np.mean(d**2))) if np.isfinite(d).all() else float("nan")
        if status == tm.TRACKING and image_error < CONVERGED_PX:
            status = tm.CONVERGED
        notice, until = self._notice
        if notice and plant.time <= until:
            message = f"{message}; {notice}" if message else notice
        centre = R_wp @ self._cylinder[0] + p_wp
        axis, radius = R_wp @ self._cylinder[1], self._cylinder[2]
        now = time.perf_counter()
        self._wall_t.append(now)
        span = self._wall_t[-1] - self._wall_t[0]
        wall = now - self._wall_start
        return Telemetry(
            t=plant.time,
            iteration=self._iteration,
            params=p,
            status=status,
            message=message,
            xi={c: m.xi[c].copy() for c in CAMERAS},
            xi_d={c: view.xi_d[c].copy() for c in CAMERAS},
            visible={c: np.asarray(m.visible[c], bool).copy() for c in CAMERAS},
            beta_min_J=beta_J,
            beta_min_L=beta_L,
            beta_min_J_d=view.beta_min_J_d,
            ER=1.0 / beta_J if beta_J > 0 else float("inf"),
            image_error_px=image_error,
            position_error_mm=(cameras["left"].p - desired["left"].p) * 1000.0,
            q=q,
            qdot_cmd=np.asarray(qdot, float).copy(),
            loop_hz=(len(self._wall_t) - 1) / span if span > 0 else 0.0,
            real_time_factor=plant.time / wall if wall > 0 else 0.0,
            cameras=cameras,
            camera_desired=desired,
            marks_world=kin.marks_world(q, p.marks),
            plate=Pose(R_wp, p_wp),
            cylinder_distance_mm=1000.0
            * distance_to_cylinder(cameras["left"].p, centre, axis, radius),
            images=images,
        )

    def _publish(self, snap: Telemetry) -> None:
        self._snapshot = snap
        with self._lock:
            self._history.append(replace(snap, images={}))
            while self._history and self._history[0].t < snap.t - HISTORY_S:
                self._history.popleft()

    def _publish_status(self, status: str) -> None:
        """Show a paused or error state, even before the first iteration has produced a snapshot."""
        msg = self._error or ("paused" if status == tm.PAUSED else "")
        snap = self._snapshot
        if snap is None:
            n = self._params.marks
            nan = {c: np.full((n, 2), np.nan) for c in CAMERAS}
            measurement = Measurement(nan, {c: np.zeros(n, bool) for c in CAMERAS}, self.plant.q)
            zero = np.zeros(len(self.plant.cam_idx))
            self._snapshot = self._telemetry(measurement, {}, zero, np.nan, np.nan, status, msg)
        elif snap.status != status or snap.params != self._params or snap.message != msg:
            self._snapshot = replace(snap, status=status, message=msg, params=self._params)

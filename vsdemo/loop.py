"""The servo loop (DESIGN §1): image → marks → depth → J (eqs. 5–6) → law (eqs. 15–16) → plant.

One ``ServoLoop`` runs synchronously (``step``) for tests and the CLI, or in a background
thread (``start``) for the web app. Parameter changes are queued and applied between
iterations; readers only ever get immutable ``Telemetry`` snapshots.

Image quantities inside the law are in normalised image units (pixels / f), so K and β_min
do not depend on the image size: the transpose law's slowest time constant is
τ = 1/(K·β_min²) with β_min read straight off the telemetry.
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
from .camera import in_view, project, world_to_camera
from .control import gain_matrix, get_law, saturate
from .detect import detect_marks
from .features import beta_min, distance_to_cylinder, image_jacobian, singular_cylinder
from .marks import mark_radii, plate_marks
from .params import Params, default_gain, updated
from .plant import Plant
from .stereo import stereo_depths
from .telemetry import Pose, Telemetry

log = logging.getLogger(__name__)

Array = NDArray[np.float64]
CAMS = ("left", "right")
#: J counts as near singular below this β_min (normalised units), i.e. ER above 10⁴: a
#: 0.1 px image error could then mean a joint error of several radians or metres.
NEAR_SINGULAR_BETA = 1e-4
#: Image RMS error (px) under which the loop reports "converged".
CONVERGED_PX = 0.5
HISTORY_S = 20.0


@dataclass(frozen=True)
class DesiredView:
    """The goal: where the camera should be relative to the plate, and what it then sees."""

    theta_d: Array  #: camera-arm joints at the desired pose
    q_d: Array  #: full configuration at the desired pose
    T_pc: dict[str, Pose]  #: desired camera poses in the plate frame (fixed to the plate)
    xi_d: dict[str, Array]  #: desired pixels per camera (n, 2)
    Z_d: dict[str, Array]  #: desired depths per camera (n,)
    J_d: Array  #: stacked J at the desired pose, normalised units
    beta_min_J_d: float
    reachable: bool  #: IK reached the target


def cams_for(features: str) -> tuple[str, ...]:
    """The cameras whose marks enter ξ."""
    return CAMS if features == "both" else (features,)


def stacked_jacobian(
    plant: Plant, q: Array, xi: dict[str, Array], Z: dict[str, Array], cams: tuple[str, ...]
) -> tuple[Array, Array]:
    """(J, L): eq. (5) over the chosen cameras in normalised units, and the image part alone."""
    rows_J, rows_L = [], []
    for cam in cams:
        L = image_jacobian(xi[cam], Z[cam], plant.K) / plant.K[0, 0]
        rows_L.append(L)
        rows_J.append(L @ plant.kin.camera_jacobian(q, cam))
    return np.vstack(rows_J), np.vstack(rows_L)


def desired_view(plant: Plant, q: Array, params: Params) -> DesiredView:
    """Solve the desired camera pose for the tilt and distance, with the plate where it is in q."""
    kin = plant.kin
    R_t, p_t = kin.nominal_camera_target(q, params.tilt_deg, params.distance_m)
    q_d, residual = kin.ik_camera(R_t, p_t, q)
    R_wp, p_wp = kin.plate_pose(q_d)
    marks_w = kin.marks_world(q_d, params.marks)
    T_pc, xi_d, Z_d = {}, {}, {}
    for cam in CAMS:
        R_wc, p_wc = kin.camera_pose(q_d, cam)
        T_pc[cam] = Pose(R_wp.T @ R_wc, R_wp.T @ (p_wc - p_wp))
        P_c = world_to_camera(marks_w, R_wc, p_wc)
        xi_d[cam], Z_d[cam] = project(P_c, plant.K), P_c[:, 2]
    J_d, _ = stacked_jacobian(plant, q_d, xi_d, Z_d, cams_for(params.features))
    return DesiredView(
        theta_d=q_d[plant.cam_idx].copy(),
        q_d=q_d,
        T_pc=T_pc,
        xi_d=xi_d,
        Z_d=Z_d,
        J_d=J_d,
        beta_min_J_d=beta_min(J_d),
        reachable=bool(residual < 1e-6),
    )


class ServoLoop:
    """The closed loop on a MuJoCo plant. Thread-safe at its public methods."""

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
        self._reset()

    # ----------------------------------------------------------------- public API
    @property
    def params(self) -> Params:
        with self._lock:
            return updated(self._params, **self._pending) if self._pending else self._params

    @property
    def paused(self) -> bool:
        return self._paused

    def set(self, **changes: Any) -> Params:
        """Queue parameter changes; they are validated and clamped now, applied next iteration.

        Raises ``ParamError`` (a ValueError) for unknown names or values that are not numbers
        or not among the choices. A law change without a gain resets K to that law's default.
        """
        if "law" in changes and "gain" not in changes:
            changes["gain"] = default_gain(updated(self.params, law=changes["law"]).law)
        with self._lock:
            merged = {**self._pending, **changes}
            new = updated(self._params, **merged)  # raises before anything is stored
            self._pending = {k: getattr(new, k) for k in merged}
        return new

    def trigger(self, kind: str) -> None:
        """Start a scripted object motion: "vertical-step" or "rotation-step"."""
        if kind not in ("vertical-step", "rotation-step"):
            raise ValueError(f"unknown motion {kind!r}; choose vertical-step or rotation-step")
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
        if self._thread is not None and self._thread.is_alive():
            return
        self._stop.clear()
        self._thread = threading.Thread(
            target=self._run, args=(realtime,), name="vsdemo-loop", daemon=True
        )
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        """Stop the thread; its renderer is closed in that thread."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None
        else:
            self.plant.close()

    def step(self) -> Telemetry:
        """One iteration, synchronously. Exceptions propagate (the thread catches them)."""
        self._apply_pending()
        snap = self._iterate()
        self._publish(snap)
        return snap

    # ----------------------------------------------------------------- internals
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
                        time.sleep(ahead)
                    elif ahead < -0.5:  # fell behind: do not try to catch up
                        wall0, sim0 = time.perf_counter(), self.plant.time
        finally:
            self.plant.close()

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
                try:
                    self.plant.start_motion(event)
                except ValueError:  # pressed again: the stroke is used up, so step back
                    self.plant.start_motion(event, reverse=True)

    def _reconfigure(self, old: Params) -> None:
        p = self._params
        if p.marks != old.marks:
            self.plant.set_layout(p.marks)
            self._prev_xi = None
        if (p.marks, p.tilt_deg, p.distance_m, p.features) != (
            old.marks,
            old.tilt_deg,
            old.distance_m,
            old.features,
        ):
            # A new desired view: ξ_d and J_d are recomputed for the plate where it is now.
            self._view = desired_view(self.plant, self.plant.q, p)

    def _reset(self) -> None:
        p = self._params
        self.plant.start_motion(None)
        self.plant.reset(self.plant.q_nominal)
        self.plant.set_layout(p.marks)
        self._view = desired_view(self.plant, self.plant.q, p)
        self.plant.reset(self._view.q_d)
        self._rng = np.random.default_rng(self._seed)
        self._prev_xi: dict[str, Array] | None = None
        self._iteration = 0
        self._error = None
        self._wall_t: collections.deque[float] = collections.deque(maxlen=30)
        self._wall_start = time.perf_counter()
        self._sim_start = self.plant.time
        with self._lock:
            self._history.clear()

    def _measure(self, n: int) -> tuple[dict[str, Array], dict[str, Any], dict[str, Any]]:
        """Marks in both images: detected (rendered) or projected (analytic), plus noise."""
        p = self._params
        xi: dict[str, Array] = {}
        visible: dict[str, Any] = {}
        if p.camera == "rendered":
            images = dict(zip(CAMS, self.plant.render(), strict=True))
            for cam in CAMS:
                xi[cam], visible[cam] = detect_marks(images[cam], n)
        else:
            truth = self.plant.true_marks_uv(n)
            Z = self.plant.true_marks_camera(n)
            r_px = self.plant.K[0, 0] * mark_radii(n)
            for cam in CAMS:
                # A mark counts as seen only when its whole disc is inside the image.
                margin = r_px / np.maximum(Z[cam][:, 2], 1e-3) + 1.0
                ok = in_view(truth[cam], self.plant.width, self.plant.height, margin)
                ok &= Z[cam][:, 2] > 0
                xi[cam] = np.where(ok[:, None], truth[cam], np.nan)
                visible[cam] = ok
            images = (
                dict(zip(CAMS, self.plant.synth_images(truth["left"], truth["right"]), strict=True))
                if self.images
                else {}
            )
        if p.noise_px > 0:
            for cam in CAMS:
                xi[cam] = xi[cam] + self._rng.normal(scale=p.noise_px, size=xi[cam].shape)
        return xi, visible, images

    def _depths(self, xi: dict[str, Array], n: int) -> dict[str, Array]:
        p = self._params
        if p.depth == "desired":
            return self._view.Z_d
        if p.depth == "true":
            Z = self.plant.true_marks_camera(n)
            return {cam: Z[cam][:, 2] for cam in CAMS}
        kin, q = self.plant.kin, self.plant.q
        _, Z_l, Z_r = stereo_depths(
            xi["left"],
            xi["right"],
            self.plant.K,
            self.plant.K,
            kin.camera_pose(q, "left"),
            kin.camera_pose(q, "right"),
        )
        return {"left": Z_l, "right": Z_r}

    def _iterate(self) -> Telemetry:
        p = self._params
        n = p.marks
        plant = self.plant
        period = 1.0 / p.vision_hz
        cams = cams_for(p.features)
        q = plant.q
        xi_now, visible, images = self._measure(n)
        xi = xi_now
        if p.latency and self._prev_xi is not None:
            xi = self._prev_xi  # the image the controller acts on is one frame old
        self._prev_xi = xi_now

        f = plant.K[0, 0]
        xi_d = self._view.xi_d
        qdot = np.zeros(len(plant.cam_idx))
        beta_J = beta_L = float("nan")
        need = CAMS if p.depth == "stereo" else cams
        lost = not all(np.isfinite(xi[c]).all() for c in need)
        status, message = tm.TRACKING, ""
        if lost:
            status = tm.MARKS_LOST
            missing = {c: int((~np.isfinite(xi[c]).all(axis=1)).sum()) for c in need}
            message = "holding: " + ", ".join(f"{c} misses {k}" for c, k in missing.items() if k)
        else:
            Z = self._depths(xi, n)
            J, L = stacked_jacobian(plant, q, xi, Z, cams)
            beta_J, beta_L = beta_min(J), beta_min(L)
            e = np.concatenate([xi[c].reshape(-1) for c in cams]) / f
            e_d = np.concatenate([xi_d[c].reshape(-1) for c in cams]) / f
            K = gain_matrix(self._view.J_d, p.gain) if p.law.startswith("transpose") else p.gain
            qdot = get_law(p.law)(J, self._view.J_d, e, e_d, K)
            qdot = saturate(qdot, plant.velocity_limits)
            if beta_J < NEAR_SINGULAR_BETA or not self._view.reachable:
                status = tm.NEAR_SINGULAR
                message = (
                    "the desired pose is out of the arm's reach"
                    if not self._view.reachable
                    else f"β_min(J) = {beta_J:.2g}: J is close to singular"
                )
        plant.step(qdot, period)
        self._iteration += 1
        return self._telemetry(xi, visible, images, qdot, beta_J, beta_L, status, message)

    def _telemetry(self, xi, visible, images, qdot, beta_J, beta_L, status, message) -> Telemetry:
        p, plant, kin = self._params, self.plant, self.plant.kin
        q = plant.q
        cams = cams_for(p.features)
        R_wp, p_wp = kin.plate_pose(q)
        cameras = {c: Pose(*kin.camera_pose(q, c)) for c in CAMS}
        desired = {
            c: Pose(R_wp @ self._view.T_pc[c].R, R_wp @ self._view.T_pc[c].p + p_wp) for c in CAMS
        }
        err = np.concatenate([(xi[c] - self._view.xi_d[c]).reshape(-1) for c in cams])
        image_error = float(np.sqrt(np.mean(err**2))) if np.isfinite(err).all() else float("nan")
        if status == tm.TRACKING and image_error < CONVERGED_PX:
            status = tm.CONVERGED
        pos_err = (cameras["left"].p - desired["left"].p) * 1000.0
        marks_w = kin.marks_world(q, p.marks)
        centre, axis = R_wp @ self._cylinder[0] + p_wp, R_wp @ self._cylinder[1]
        radius = self._cylinder[2]
        now = time.perf_counter()
        self._wall_t.append(now)
        hz = (
            (len(self._wall_t) - 1) / (self._wall_t[-1] - self._wall_t[0])
            if len(self._wall_t) > 1
            else 0.0
        )
        wall = now - self._wall_start
        rtf = (plant.time - self._sim_start) / wall if wall > 0 else 0.0
        return Telemetry(
            t=plant.time,
            iteration=self._iteration,
            params=p,
            status=status,
            message=message,
            xi={c: xi[c].copy() for c in CAMS},
            xi_d={c: self._view.xi_d[c].copy() for c in CAMS},
            visible={c: np.asarray(visible[c], bool).copy() for c in CAMS},
            beta_min_J=beta_J,
            beta_min_L=beta_L,
            beta_min_J_d=self._view.beta_min_J_d,
            ER=1.0 / beta_J if beta_J > 0 else float("inf"),
            image_error_px=image_error,
            position_error_mm=pos_err,
            q=q.copy(),
            qdot_cmd=np.asarray(qdot, float).copy(),
            loop_hz=hz,
            real_time_factor=rtf,
            cameras=cameras,
            camera_desired=desired,
            marks_world=marks_w,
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
        snap = self._snapshot
        if snap is not None and (snap.status != status or snap.params != self._params):
            msg = self._error or ("paused" if status == tm.PAUSED else "")
            self._snapshot = replace(snap, status=status, message=msg, params=self._params)

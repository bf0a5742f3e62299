"""The servo loop and the paper's experiment (§4, Figs. 5–10), headless."""

import json
import subprocess
import sys
import time

import numpy as np
import pytest

from vsdemo import telemetry as tm
from vsdemo.experiments import cylinder_angle_deg, run_experiment, settle_time, tilt_sweep
from vsdemo.loop import ServoLoop
from vsdemo.params import DEPTHS, GAIN_PER_VISION_HZ, SPECS, ParamError, Params, default_gain


@pytest.fixture(scope="module")
def paper_runs():
    """The vertical step of §4 with the defaults (transpose-desired, stereo depth, 8° tilt)."""
    return {
        n: run_experiment("vertical-step", Params(marks=n), duration=30.0).summary
        for n in (3, 4, 5)
    }


def test_vertical_step_reproduces_the_papers_ordering(paper_runs):
    r3, r4, r5 = paper_runs[3], paper_runs[4], paper_runs[5]
    # 5 marks: converges, under 5 mm, fast (Fig. 10).
    assert r5["converged"] and r5["final_position_error_mm"] < 5.0
    assert r5["settle_time_s"] is not None and r5["settle_time_s"] < 10.0
    # 4 marks: settles, but sluggishly (Fig. 9).
    assert r4["settle_time_s"] is not None
    assert r4["settle_time_s"] >= 3.0 * r5["settle_time_s"]
    # 3 marks: does not settle, or ends worst (Fig. 8).
    assert r3["settle_time_s"] is None or r3["final_position_error_mm"] > max(
        r4["final_position_error_mm"], r5["final_position_error_mm"]
    )
    # Eq. 14 at the desired pose, on the robot: more marks, larger β_min.
    assert r3["beta_min_desired"] < r4["beta_min_desired"] < r5["beta_min_desired"]


def test_settle_times_follow_tau_one_over_K_beta_squared(paper_runs):
    # The slowest mode's rate is k·β²/(β² + μ²) (control.gain_matrix): the ratio of settle
    # times of 4 and 5 marks is predicted by β_min alone, within the transient's slack.
    from vsdemo.control import MU

    def tau(r):
        b = r["beta_min_desired"]
        return (b**2 + MU**2) / (r["gain"] * b**2)

    predicted = tau(paper_runs[4]) / tau(paper_runs[5])
    measured = paper_runs[4]["settle_time_s"] / paper_runs[5]["settle_time_s"]
    assert 0.5 * predicted < measured < 2.0 * predicted


def test_settle_time_metric():
    t = np.arange(0, 5, 0.5)
    err = np.array([0, 0, 20, 10, 6, 4, 6, 4, 3, 2])
    assert settle_time(t, err, 1.0) == pytest.approx(2.5)
    assert settle_time(t, np.full(10, 9.0), 1.0) is None
    assert settle_time(t, np.zeros(10), 1.0) == 0.0


def test_rendered_loop_closes_on_real_images():
    loop = ServoLoop(params=Params(camera="rendered", marks=5))
    try:
        first = loop.step()
        assert first.status in (tm.TRACKING, tm.CONVERGED)
        loop.trigger("vertical-step")
        peak = 0.0
        for _ in range(60):  # 2 s
            s = loop.step()
            assert s.status != tm.MARKS_LOST
            peak = max(peak, s.position_error_norm_mm)
        assert s.images["left"].shape == (240, 320, 3)
        # The plate rose 120 mm; the camera followed it on rendered, detected marks.
        assert peak > 20.0
        assert s.position_error_mm[2] > -0.5 * peak
        assert np.isfinite(s.beta_min_J)
    finally:
        loop.stop()


def test_stereo_depth_gives_the_true_jacobian():
    loops = {d: ServoLoop(params=Params(depth=d, tilt_deg=5.0)) for d in ("stereo", "true")}
    snaps = {d: loop.step() for d, loop in loops.items()}
    assert snaps["stereo"].beta_min_J == pytest.approx(snaps["true"].beta_min_J, rel=1e-6)


def test_marks_out_of_view_hold_the_arm():
    loop = ServoLoop(params=Params(marks=4))
    loop.step()
    # Drive the object arm's shoulder so the plate swings out of both images.
    plant = loop.plant
    q = plant.q.copy()
    q[plant.obj_idx[0]] += 0.5
    plant.reset(q)
    q_cam = plant.q_cam.copy()
    s = loop.step()
    assert s.status == tm.MARKS_LOST and "holding" in s.message
    assert np.array_equal(s.qdot_cmd, np.zeros_like(s.qdot_cmd))
    assert np.allclose(plant.q_cam, q_cam, atol=1e-4)
    assert not np.isfinite(s.image_error_px)


def test_singular_J_is_damped_never_nan():
    for law in ("pinv-current", "dls", "transpose-desired"):
        loop = ServoLoop(
            params=Params(marks=3, features="left", tilt_deg=cylinder_angle_deg(), law=law)
        )
        for _ in range(5):
            s = loop.step()
            assert np.isfinite(s.qdot_cmd).all()
        assert s.status == tm.NEAR_SINGULAR and "singular" in s.message


def test_parameters_are_validated_and_clamped():
    loop = ServoLoop()
    p = loop.set(gain=1e9, tilt_deg=-99, noise_px=-1)
    # K is capped at 1.5× the vision rate, where the discrete loop is still stable (k·T < 2).
    assert p.gain == min(SPECS["gain"].hi, GAIN_PER_VISION_HZ * p.vision_hz)
    assert p.tilt_deg == SPECS["tilt_deg"].lo and p.noise_px == 0
    assert loop.set(vision_hz=5).gain == 7.5
    for bad in ({"marks": 7}, {"law": "magic"}, {"tilt_deg": "nan"}, {"gain": "lots"}, {"x": 1}):
        with pytest.raises(ParamError):
            loop.set(**bad)
    assert loop.params.gain == 7.5 and loop.params.tilt_deg == -15  # bad calls lost nothing
    loop.step()
    assert loop.snapshot().params.tilt_deg == SPECS["tilt_deg"].lo


def test_tilt_change_recomputes_the_goal():
    loop = ServoLoop(params=Params(tilt_deg=8.0))
    before = loop.step()
    loop.set(tilt_deg=12.0)
    after = loop.step()
    assert not np.allclose(before.xi_d["left"], after.xi_d["left"])
    assert after.position_error_norm_mm > 30.0  # the goal moved ~70 mm around the plate


def test_thread_reports_exceptions_and_stays_up(monkeypatch):
    loop = ServoLoop()
    real_step = loop.plant.step
    calls = {"n": 0}

    def flaky(qdot, period):
        calls["n"] += 1
        if calls["n"] == 5:
            raise RuntimeError("injected fault")
        real_step(qdot, period)

    monkeypatch.setattr(loop.plant, "step", flaky)
    loop.start(realtime=False)
    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            s = loop.snapshot()
            if s is not None and s.status == tm.ERROR:
                break
            time.sleep(0.01)
        assert s.status == tm.ERROR and "injected fault" in s.message
        assert loop._thread.is_alive()
        loop.reset()
        while time.monotonic() < deadline:
            s = loop.snapshot()
            if s.status != tm.ERROR and s.iteration > 2:
                break
            time.sleep(0.01)
        assert s.status != tm.ERROR
    finally:
        loop.stop()
    assert loop._thread is None


def test_tilt_sweep_dips_on_the_singular_cylinder():
    angle = cylinder_angle_deg()
    assert angle == pytest.approx(3.972, abs=1e-3)
    # The ideal 6-DOF mount feels the cylinder on both sides (Fig. 2); on the axis it does not.
    b = tilt_sweep("free_camera", 3, tilts_deg=[8.0, angle, -angle, 0.0])
    assert b[1] < 0.01 * b[0] and b[2] < 0.01 * b[0] and b[3] > 0.1 * b[0]
    # The SCARA camera arm makes only 3 translations and a yaw: J = L·ᶜJ_ARM goes singular
    # only where L's null twist is one the arm can make, which with this triangle is on the
    # +tilt side alone (DESIGN §4).
    b = tilt_sweep("dual_arm", 3, tilts_deg=[8.0, angle, -angle, 0.0])
    assert b[1] < 0.01 * b[0]
    assert b[2] > 0.5 * b[0] and b[3] > 0.5 * b[0]


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "vsdemo.cli", *args], capture_output=True, text=True, timeout=300
    )


def test_cli_run_json_and_outputs(tmp_path):
    r = run_cli("run", "--marks", "5", "--duration", "3", "--json", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)  # exactly one JSON object
    for key in [
        "experiment",
        "marks",
        "law",
        "depth",
        "camera",
        "gain",
        "duration_s",
        "beta_min_desired",
        "settle_time_s",
        "final_image_error_px",
        "final_position_error_mm",
        "max_position_error_mm",
        "converged",
        "loop_rate_hz",
        "real_time_factor",
    ]:
        assert key in summary
    assert summary["duration_s"] == pytest.approx(3.0, abs=0.034)
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    lines = (tmp_path / "timeseries.csv").read_text().splitlines()
    assert lines[0].startswith("t_s,") and len(lines) == 1 + 91  # 3 s at 33 ms periods


def test_cli_bad_input_exits_2(tmp_path):
    bad = tmp_path / "broken.xml"
    bad.write_text("<mujoco><worldbody><body></mujoco>")
    r = run_cli("run", "--scene", str(bad), "--duration", "2")
    assert r.returncode == 2 and str(bad) in r.stderr
    r = run_cli("run", "--scene", str(tmp_path / "missing.xml"), "--duration", "2")
    assert r.returncode == 2 and "missing.xml" in r.stderr
    r = run_cli("serve", "--port", "0", "--scene", str(bad))  # the app's options, via the CLI
    assert r.returncode == 2 and str(bad) in r.stderr
    cases = [
        (["--gain", "-5"], "--gain"),
        (["--tilt", "40"], "--tilt 40"),
        (["--seed", "-1"], "--seed"),
        (["--duration", "0.5"], "--duration"),
        (["--out", "/proc/no/such/dir"], "--out"),
        (["--marks", "6"], "--marks"),
    ]
    for args, words in cases:
        r = run_cli("run", *args)
        assert r.returncode == 2 and words in r.stderr, (args, r.stderr)
        assert "Traceback" not in r.stderr


def test_cli_tilt_sweep_marks_the_cylinder():
    r = run_cli("run", "--experiment", "tilt-sweep", "--features", "left", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    tilts = np.array(out["tilt_deg"])
    b3, b5 = np.array(out["beta_min"]["3"]), np.array(out["beta_min"]["5"])
    near = np.argmin(np.abs(tilts - out["cylinder_tilt_deg"]))
    assert b3[near] < 0.05 * np.nanmax(b3)  # the dip, 0.25° grid from the exact angle
    assert (b5 > b3).all()  # eq. 14 along the whole sweep


def test_pinv_law_equalises_speed_but_amplifies_noise_by_ER():
    # Pseudo-inverse: every mark count settles alike; image noise reaches the 3D pose scaled by
    # ER = 1/β_min (eq. 12), so the steady 3D jitter ranks as the sensitivities do.
    settle, jitter, ER = {}, {}, {}
    for n in (3, 4, 5):
        clean = run_experiment("vertical-step", Params(marks=n, law="pinv-current"), duration=8)
        noisy = run_experiment(
            "vertical-step", Params(marks=n, law="pinv-current", noise_px=0.3), duration=15
        )
        settle[n] = clean.summary["settle_time_s"]
        ER[n] = 1.0 / clean.summary["beta_min_desired"]
        t, e = noisy.series["t"], np.linalg.norm(noisy.series["err"], axis=1)
        jitter[n] = float(np.sqrt(np.mean(e[t > 10] ** 2)))
    assert max(settle.values()) < 1.2 * min(settle.values())
    assert jitter[3] > jitter[4] > jitter[5]
    predicted, measured = ER[3] / ER[5], jitter[3] / jitter[5]
    assert 0.5 * predicted < measured < 2.0 * predicted


def test_one_frame_latency_acts_on_the_previous_image():
    runs = {
        lat: run_experiment("vertical-step", Params(marks=5, latency=lat), duration=6).series
        for lat in (False, True)
    }
    # The controller sees each image one period late: its ξ trails the prompt run's by a frame.
    prompt, late = runs[False]["xi"], runs[True]["xi"]
    moving = np.linalg.norm(np.diff(prompt, axis=0), axis=1) > 1e-6
    k = np.flatnonzero(moving)[0] + 1
    np.testing.assert_allclose(late[k + 1], prompt[k], atol=1e-9)
    assert not np.allclose(late[k + 1], prompt[k + 1])


def _run_goal_change(depth, law, steps=60, **change):
    loop = ServoLoop(params=Params(law=law, depth=depth, marks=5), images=False)
    loop.step()
    loop.set(**change)
    return np.array([loop.step().cameras["left"].p for _ in range(steps)])


def test_depth_source_enters_through_the_current_jacobian_only():
    # The paper's law uses J_d alone: the depth source cannot change its motion.
    paths = {d: _run_goal_change(d, "transpose-desired", distance_m=0.8) for d in DEPTHS}
    assert np.array_equal(paths["stereo"], paths["desired"])
    # A current-J law builds J from the chosen depths: stereo matches the truth, while the
    # goal's depth (the conventional method) is 20 % off at the start and bends the path.
    paths = {d: _run_goal_change(d, "pinv-current", distance_m=0.8) for d in DEPTHS}
    assert np.abs(paths["stereo"] - paths["true"]).max() < 1e-6
    assert np.abs(paths["desired"] - paths["true"]).max() > 1e-3


def test_right_camera_features_alone_servo():
    loop = ServoLoop(params=Params(features="right", depth="desired", marks=5), images=False)
    loop.step()
    loop.trigger("vertical-step")
    for _ in range(300):
        s = loop.step()
    assert s.status == tm.CONVERGED and s.position_error_norm_mm < 5.0


def test_tracking_resumes_when_the_marks_come_back():
    loop = ServoLoop(params=Params(marks=4), images=False)
    loop.step()
    plant = loop.plant
    q_home = plant.q.copy()
    q_away = q_home.copy()
    q_away[plant.obj_idx[0]] += 0.5
    plant.reset(q_away)
    assert loop.step().status == tm.MARKS_LOST
    plant.reset(q_home)
    assert loop.step().status in (tm.TRACKING, tm.CONVERGED)


def test_law_change_mid_run_is_safe_and_resets_the_gain():
    loop = ServoLoop(params=Params(marks=5), images=False)
    loop.step()
    loop.trigger("vertical-step")
    for _ in range(20):
        loop.step()
    loop.set(law="pinv-current")
    s = loop.step()
    assert s.params.law == "pinv-current" and s.params.gain == default_gain("pinv-current")
    for _ in range(90):
        s = loop.step()
    assert np.isfinite(s.qdot_cmd).all() and s.position_error_norm_mm < 5.0


def test_double_trigger_is_ignored_then_steps_back():
    loop = ServoLoop(images=False)
    loop.step()
    z0 = loop.snapshot().plate.p[2]
    loop.trigger("vertical-step")
    loop.step()
    loop.trigger("vertical-step")  # while the plate still moves
    s = loop.step()
    assert s.status != tm.ERROR and "still moving" in s.message
    for _ in range(30):
        s = loop.step()
    assert s.plate.p[2] - z0 == pytest.approx(0.120, abs=1e-3)
    loop.trigger("vertical-step")  # the stroke is used up: back down
    for _ in range(30):
        s = loop.step()
    assert s.plate.p[2] - z0 == pytest.approx(0.0, abs=1e-3)


def test_an_error_before_the_first_snapshot_is_still_shown(monkeypatch):
    loop = ServoLoop(images=False)

    def broken():
        raise RuntimeError("no camera today")

    monkeypatch.setattr(loop, "_iterate", broken)
    loop.start(realtime=False)
    try:
        deadline = time.monotonic() + 10
        while (loop.snapshot() is None) and time.monotonic() < deadline:
            time.sleep(0.01)
        s = loop.snapshot()
        assert s is not None and s.status == tm.ERROR and "no camera today" in s.message
        with pytest.raises(RuntimeError):
            loop.step()  # never alongside the thread
    finally:
        loop.stop()


def test_unreachable_goal_keeps_the_previous_one():
    loop = ServoLoop(images=False)
    before = loop.step().xi_d["left"]
    loop.set(distance_m=0.70, tilt_deg=15.0)
    s = loop.step()
    assert "out of the arm's reach" in s.message
    np.testing.assert_array_equal(s.xi_d["left"], before)
    # The parameters say what the loop does: they snap back to the goal it kept.
    assert (
        (s.params.distance_m, s.params.tilt_deg)
        == (1.0, 8.0)
        == (
            loop.params.distance_m,
            loop.params.tilt_deg,
        )
    )


def test_figures_and_bench_commands(tmp_path):
    from vsdemo.bench import run_bench

    r = run_cli("figures", "--out", str(tmp_path), "--duration", "2")
    assert r.returncode == 0, r.stderr
    for name in ("image_plane.png", "error_3d.png", "beta_min_tilt.png", "law_comparison.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    b = run_bench(seconds=0.2, repeats=3)
    assert set(b["stages_ms"]) >= {"render_both_cameras", "detect_both_images", "triangulate"}
    assert all(v > 0 for v in b["stages_ms"].values())
    assert b["rendered_loop_hz"] > 0 and b["analytic_real_time_factor"] > 0


def test_rendering_failure_falls_back_to_the_analytic_camera(monkeypatch):
    loop = ServoLoop(params=Params(camera="rendered"))

    def no_gl():
        raise RuntimeError("EGL_BAD_DISPLAY")

    monkeypatch.setattr(loop.plant, "render", no_gl)
    s = loop.step()
    assert s.params.camera == "analytic" and "EGL_BAD_DISPLAY" in s.message
    assert s.status in (tm.TRACKING, tm.CONVERGED) and s.images["left"].shape == (240, 320, 3)


def test_transpose_law_filters_noise_that_pinv_passes_on():
    # Holding the goal under 0.3 px of noise: the pseudo-inverse passes noise to the pose
    # scaled by ER, while the transpose law's weak directions are too slow to follow it.
    from vsdemo.experiments import noise_jitter

    pinv = noise_jitter(Params(marks=3, law="pinv-current", noise_px=0.3))
    transpose = noise_jitter(Params(marks=3, law="transpose-desired", noise_px=0.3))
    assert pinv > 3.0 * transpose
    assert noise_jitter(Params(marks=3, law="pinv-current", noise_px=0.0)) < 1e-6

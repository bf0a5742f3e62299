"""The web layer without a browser: wiring, server-side clamping, sync, bad scenes.

One app (analytic camera mode, port 0) is shared by the module. A misbehaving client is
simulated with a real websocket client sending the ``GuiUpdateMessage`` a browser sends,
so the values travel viser's own path: its message handler casts them, stores them in the
handle and runs our callbacks in its thread pool.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
import pytest

from vsdemo.params import SPECS, Params

viser = pytest.importorskip("viser")


def wait_until(pred: Callable[[], bool], timeout: float = 15.0, what: str = "condition") -> None:
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if pred():
            return
        time.sleep(0.02)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


_SENTINELS = iter(np.round(np.arange(1.05, 2.0, 0.05), 2).tolist())


def in_range(p: Params) -> bool:
    for name, spec in SPECS.items():
        v = getattr(p, name)
        if spec.choices is not None:
            if v not in spec.choices:
                return False
        elif not (math.isfinite(v) and spec.lo <= v <= spec.hi):
            return False
    return True


@pytest.fixture(scope="module")
def app():
    from vsdemo.loop import ServoLoop
    from vsdemo.web import WebApp

    loop = ServoLoop("dual_arm", Params(camera="analytic"))
    loop.start()
    web = WebApp(loop, port=0)
    try:
        wait_until(lambda: loop.snapshot() is not None, 30, "a first snapshot")
        yield web
    finally:
        loop.stop()
        web.close()


@pytest.fixture
def client(app):
    from vsdemo.web.loadtest import WireClient

    c = WireClient(app.port)
    wait_until(lambda: len(app.server.get_clients()) >= 1, 10, "the client to connect")
    yield c
    c.close()


@pytest.fixture(autouse=True)
def defaults(request):
    """Each test starts from the default parameters (camera stays analytic)."""
    if "app" in request.fixturenames:
        web = request.getfixturevalue("app")
        d = Params()
        web.session.apply_params(**{k: getattr(d, k) for k in SPECS if k != "camera"})
    yield


def uuid_of(app, name: str) -> str:
    return app.session.controls[name].handle._impl.uuid


# ----------------------------------------------------------------------------- wiring
def test_port_is_bound_and_url_printed_form(app):
    assert app.port > 0
    assert app.url == f"http://127.0.0.1:{app.port}"


def test_a_control_for_every_spec_with_its_range(app):
    controls = app.session.controls
    assert set(controls) == set(SPECS)
    for name, spec in SPECS.items():
        c = controls[name]
        h = c.handle
        if spec.choices is None:
            assert c.kind == "slider"
            assert (h.min, h.max, h.step) == (spec.lo, spec.hi, spec.step), name
        elif set(spec.choices) == {False, True}:
            assert c.kind == "checkbox"
        else:
            assert c.kind == "dropdown"
            assert tuple(h.options) == tuple(str(x) for x in spec.choices), name
        assert spec.label in h.label


def test_buttons_readouts_images_plots_exist(app):
    s = app.session
    labels = {k: b.label for k, b in s.buttons.items()}
    assert labels["vertical-step"] == "Vertical step 120 mm (paper)"
    assert labels["rotation-step"] == "Rotation step"
    assert labels["reset"] == "Reset"
    assert labels["pause"] in ("Pause", "Resume")
    assert set(s.images) == {"left", "right"}
    for p in (s.plots.beta, s.plots.sweep, s.plots.features, s.plots.error3d):
        assert len(p.data) == len(p.series)
    assert len(s.lesson_buttons) == 4
    assert [t for t in s.tabs._tab_labels] == ["Control", "Plots", "Guide"]


def test_readouts_move_after_the_loop_runs(app):
    loop, s = app.loop, app.session
    wait_until(lambda: 'data-testid="beta"' in s.headline.content, 10, "the headline")
    t0 = loop.snapshot().t
    wait_until(lambda: loop.snapshot().t > t0 + 0.5, 10, "the loop to advance")
    snap = loop.snapshot()
    wait_until(
        lambda: any(f"{h.beta_min_J:.4g}" in s.headline.content for h in loop.history(2.0)),
        5,
        "a recent β_min(J) in the headline",
    )
    before = s.details.content
    wait_until(lambda: s.details.content != before, 5, "the details to change (sim time)")
    # images carry overlays: not the raw camera image any more
    img = s.images["left"].image
    assert img.shape == snap.images["left"].shape
    assert not np.array_equal(img, snap.images["left"])


def test_ui_thread_keeps_pushing_images(app):
    r = app.session.rates
    n0, t0 = r.images, time.perf_counter()
    time.sleep(2.0)
    fps = (r.images - n0) / (time.perf_counter() - t0)
    # A loose floor only: timing belongs in the load test; this catches a stalled thread.
    assert fps > 5, fps


# ----------------------------------------------------------------------------- to the loop
def test_client_change_reaches_the_loop(app, client):
    client.send_gui_update(uuid_of(app, "tilt_deg"), value=3.5)
    wait_until(lambda: app.loop.params.tilt_deg == 3.5, 5, "tilt 3.5 in the loop")
    client.send_gui_update(uuid_of(app, "marks"), value="4")
    wait_until(lambda: app.loop.params.marks == 4, 5, "4 marks in the loop")
    client.send_gui_update(uuid_of(app, "law"), value="pinv-current")
    wait_until(lambda: app.loop.params.law == "pinv-current", 5, "the law")
    # a law change resets the gain to that law's default: the slider follows
    wait_until(
        lambda: app.session.controls["gain"].handle.value == app.loop.params.gain,
        5,
        "the gain slider to follow the loop",
    )
    client.send_gui_update(uuid_of(app, "latency"), value=True)
    wait_until(lambda: app.loop.params.latency is True, 5, "latency on")


def test_out_of_range_numbers_are_clamped_and_the_widget_snaps(app, client):
    from vsdemo.params import updated

    # the loop's own rule: SPECS' range, and a gain cap that depends on the vision rate
    top = updated(app.loop.params, gain=1e9).gain
    assert 0 < top <= SPECS["gain"].hi
    client.send_gui_update(uuid_of(app, "gain"), value=1e9)
    wait_until(lambda: app.loop.params.gain == top, 5, "gain clamped to its max")
    handle = app.session.controls["gain"].handle
    wait_until(lambda: handle.value == top, 5, "the gain slider to snap back")
    client.send_gui_update(uuid_of(app, "tilt_deg"), value=-1000)
    wait_until(lambda: app.loop.params.tilt_deg == SPECS["tilt_deg"].lo, 5, "tilt clamped")
    assert "clamped" in (app.session.notice() or "")
    assert in_range(app.loop.params)


@pytest.mark.parametrize(
    ("name", "bad"),
    [
        ("gain", float("nan")),
        ("gain", float("inf")),
        ("noise_px", "garbage"),  # viser's float() cast refuses it before any callback
        ("law", "banana"),
        ("depth", 42),
        ("marks", "7"),
        ("features", ""),
        ("camera", "rendered; rm -rf /"),
    ],
)
def test_garbage_is_refused_and_the_loop_stays_in_range(app, client, name, bad):
    before = getattr(app.loop.params, name)
    sentinel = next(_SENTINELS)  # a tilt no other test uses, so it is a real change
    client.send_gui_update(uuid_of(app, name), value=bad)
    # A good value sent after the bad one: once it has arrived, viser has received the bad
    # one too (its callbacks run in a thread pool, so the bad one may still be running; a
    # late refusal cannot change the loop either).
    tilt = uuid_of(app, "tilt_deg")
    client.send_gui_update(tilt, value=sentinel)
    wait_until(lambda: app.loop.params.tilt_deg == sentinel, 10, "the sentinel tilt")
    time.sleep(0.2)
    handle = app.session.controls[name].handle
    control = app.session.controls[name]
    # Whatever the client sent, the widget ends up showing the loop's value again ...
    wait_until(
        lambda: handle.value == control.to_widget(getattr(app.loop.params, name)),
        5,
        f"{name} widget to show the loop's value",
    )
    # ... and the loop never left its range, nor changed.
    assert getattr(app.loop.params, name) == before
    assert in_range(app.loop.params)
    snap = app.loop.snapshot()
    assert snap is not None and in_range(snap.params)


def test_programmatic_updates_do_not_feed_back(app):
    """Assigning a widget from Python (readouts, snap-backs) never reaches the loop."""
    h = app.session.controls["noise_px"].handle
    h.value = 2.5  # what the UI thread does when it shows a value; fires on_update(client=None)
    time.sleep(0.3)
    assert app.loop.params.noise_px == 0.0


def test_buttons_call_the_loop(app, client, monkeypatch):
    calls: list[str] = []
    monkeypatch.setattr(app.loop, "trigger", lambda k: calls.append(k))
    for key in ("vertical-step", "rotation-step"):
        b = app.session.buttons[key]
        client.send_gui_update(b._impl.uuid, value=True)
    wait_until(lambda: sorted(calls) == ["rotation-step", "vertical-step"], 5, "both triggers")
    pause = app.session.buttons["pause"]
    client.send_gui_update(pause._impl.uuid, value=True)
    wait_until(lambda: app.loop.paused, 5, "pause")
    wait_until(lambda: pause.label == "Resume", 5, "the button to say Resume")
    client.send_gui_update(pause._impl.uuid, value=True)
    wait_until(lambda: not app.loop.paused, 5, "resume")


def test_lesson_setup_goes_through_the_loop(app, client):
    from vsdemo.web.lessons import lessons

    first = lessons()[0]
    client.send_gui_update(app.session.lesson_buttons[0]._impl.uuid, value=True)
    for k, v in first.setup.items():
        wait_until(lambda k=k, v=v: getattr(app.loop.params, k) == v, 5, f"lesson sets {k}")
    assert app.session.controls["marks"].handle.value == "3"


def test_tilt_sweep_arrives_off_the_ui_thread(app):
    plots = app.session.plots
    wait_until(lambda: plots._sweep_y is not None, 60, "the β_min-vs-tilt sweep")
    wait_until(lambda: len(plots.sweep.data[0]) > 100, 10, "the sweep drawn")
    x, y, yl, now = plots.sweep.data
    assert len(x) == len(y) == len(yl) == len(now) > 100
    assert all(np.isfinite(a).all() for a in (x, y, yl, now))  # uPlot breaks on NaN
    assert np.all(np.diff(x) >= 0)
    # the red cursor: one sample at the top of the locked axis, at the current tilt
    lo, hi = plots.sweep.scales["y"]["range"]
    assert now.max() == hi and (now < lo).sum() == len(now) - 1
    assert x[np.argmax(now)] == pytest.approx(app.loop.params.tilt_deg)


# ----------------------------------------------------------------------------- 3D scene
def test_three_marks_show_the_cylinder_and_light_it_near(app):
    from vsdemo.features import cylinder_tilt_deg
    from vsdemo.web.lessons import CYLINDER_RADIUS_M

    scene = app.session.scene
    app.session.apply_params(marks=3, features="left")
    wait_until(lambda: app.loop.snapshot().params.marks == 3, 5, "3 marks")
    wait_until(lambda: scene.cylinder.visible or scene.cylinder_hot.visible, 5, "cylinder")
    assert all(n.visible for n in scene.mark_nodes[3])
    assert not any(n.visible for n in scene.mark_nodes[5])
    # Put the goal on the cylinder and start there (reset): the red twin shows.
    app.session.apply_params(tilt_deg=round(cylinder_tilt_deg(CYLINDER_RADIUS_M, 1.0), 2))
    app.loop.reset()
    wait_until(
        lambda: abs(app.loop.snapshot().cylinder_distance_mm) < 5.0, 20, "camera on cylinder"
    )
    wait_until(lambda: scene.cylinder_hot.visible and not scene.cylinder.visible, 5, "red")
    app.session.apply_params(marks=5)
    wait_until(lambda: not scene.cylinder.visible and not scene.cylinder_hot.visible, 5, "off")


def test_the_loop_model_is_not_touched(app):
    # mjviser scales model.vis; it gets a copy, so the loop's model keeps the scene's values
    import mujoco

    fresh = mujoco.MjModel.from_xml_path(str(app.loop.scene_path))
    assert app.loop.model.vis.scale.framewidth == pytest.approx(fresh.vis.scale.framewidth)


# ----------------------------------------------------------------------------- main()
def test_bad_scene_path_exits_2_and_names_the_file(capsys, tmp_path):
    from vsdemo.web import main

    missing = tmp_path / "no_such_scene.xml"
    assert main(["--scene", str(missing), "--port", "0"]) == 2
    assert "no_such_scene.xml" in capsys.readouterr().err

    broken = tmp_path / "broken_scene.xml"
    broken.write_text("<mujoco><worldbody><body name='x'><geom type='box'")
    assert main(["--scene", str(broken), "--port", "0"]) == 2
    assert "broken_scene.xml" in capsys.readouterr().err


def test_lan_addresses_are_plain_ipv4():
    from vsdemo.web import lan_addresses

    for a in lan_addresses():
        parts = a.split(".")
        assert len(parts) == 4 and all(p.isdigit() for p in parts) and not a.startswith("127.")


def test_a_loop_exception_shows_in_the_ui_and_reset_recovers(app, monkeypatch):
    loop, s = app.loop, app.session
    real_step = loop.plant.step

    def broken(qdot, period):
        raise RuntimeError("servo amplifier fault")

    monkeypatch.setattr(loop.plant, "step", broken)
    wait_until(lambda: "servo amplifier fault" in s.headline.content, 10, "the error in the UI")
    assert "error" in s.headline.content and app.server is not None
    monkeypatch.setattr(loop.plant, "step", real_step)
    loop.reset()
    wait_until(lambda: "servo amplifier fault" not in s.headline.content, 10, "recovery")
    assert loop.running


def test_scene_nodes_are_a_fixed_pool(app, client):
    # Changing layouts and goals only moves nodes and toggles visibility: no node is added,
    # and viser's message buffer does not grow with the changes.
    server = app.server
    wait_until(lambda: app.loop.snapshot() is not None, 5, "a snapshot")
    nodes0 = len(server.scene._handle_from_node_name)
    for marks, tilt in [(3, 2.0), (4, -5.0), (5, 10.0), (3, 3.9), (5, 8.0)] * 2:
        client.send_gui_update(uuid_of(app, "marks"), value=str(marks))
        client.send_gui_update(uuid_of(app, "tilt_deg"), value=tilt)
        wait_until(lambda m=marks, t=tilt: app.loop.params.marks == m, 5, "marks")
        wait_until(lambda t=tilt: app.loop.params.tilt_deg == t, 5, "tilt")
        wait_until(lambda m=marks: app.loop.snapshot().params.marks == m, 5, "a new snapshot")
    time.sleep(0.3)
    assert len(server.scene._handle_from_node_name) == nodes0


def test_marks_lost_shows_in_the_ui_and_the_arm_holds(app):
    loop, s = app.loop, app.session
    loop.pause()
    wait_until(lambda: loop.snapshot().status == "paused", 5, "pause")
    plant = loop.plant
    q = plant.q.copy()
    q[plant.obj_idx[0]] += 0.5  # swing the plate out of both images
    plant.reset(q)
    loop.resume()
    wait_until(lambda: "marks lost" in s.headline.content, 10, "'marks lost' in the UI")
    snap = loop.snapshot()
    assert snap.status == "marks lost" and not snap.qdot_cmd.any()
    loop.reset()
    wait_until(lambda: "marks lost" not in s.headline.content, 10, "tracking again")

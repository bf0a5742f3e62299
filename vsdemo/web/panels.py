"""GUI building blocks: parameter controls built from ``params.SPECS``, the readouts block
and the uPlot charts. Nothing here talks to the loop; ``session.Session`` wires them up.

Every range, step and choice comes from SPECS: this module only decides which widget shows
a spec (slider, dropdown or checkbox) and how its value converts to and from the widget.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser
from viser import uplot

from .. import telemetry as tm
from ..control import MU
from ..overlay import MARK_HEX
from ..params import SPECS, Params, Spec

#: Which folder each parameter sits in, in order. A SPECS entry missing here still gets a
#: control, in a last folder, so the GUI can never lag behind the table.
GROUPS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("Plate and camera", ("marks", "tilt_deg", "distance_m")),
    ("Control law", ("law", "gain", "depth", "features")),
    ("Vision", ("camera", "vision_hz", "noise_px", "latency")),
)

#: Short explanations shown on hover.
HINTS: dict[str, str] = {
    "gain": (
        "k, in 1/s. Transpose laws use the constant K = k(J_dᵀJ_d + μ²I)⁻¹: each direction of "
        "J decays at k·σᵢ²/(σᵢ² + μ²), the weakest slowest. Pinv laws decay at k."
    ),
    "law": "transpose-desired is the paper's law θ̇ = −K·J_dᵀ(ξ − ξ_d) (eqs. 15–16).",
    "depth": "Depth Z of each mark in eq. (6): triangulated, frozen at the goal, or exact.",
    "marks": "The plates of Fig. 3: triangle, square, square plus a mark on a 60 mm post.",
    "tilt_deg": "Viewing angle off the plate normal: moves the camera centre around the plate.",
    "distance_m": "Distance of the left camera from the plate centre at the goal.",
    "noise_px": "Gaussian noise added to every measured mark position.",
    "camera": "rendered: MuJoCo images + OpenCV detection. analytic: exact projection.",
    "features": "Which camera's marks enter ξ (stereo depth always uses both).",
    "vision_hz": "Control period: one image, one Jacobian, one command per frame.",
    "latency": "Act on the previous frame's marks (one frame of delay).",
}


def label_for(spec: Spec) -> str:
    return f"{spec.label} ({spec.unit})" if spec.unit else spec.label


@dataclass
class Control:
    """One parameter's widget and its value conversions."""

    name: str
    spec: Spec
    kind: str  #: "slider", "dropdown" or "checkbox"
    handle: Any  #: the viser GUI handle

    def to_widget(self, value: Any) -> Any:
        """A Params value as the widget holds it."""
        if self.kind == "dropdown":
            return str(value)
        if self.kind == "checkbox":
            return bool(value)
        return float(value)

    def from_widget(self, raw: Any) -> Any:
        """A widget value (possibly garbage from a client) as a candidate Params value.

        Dropdown strings map back to their choice; anything unrecognised passes through
        unchanged, so that ``params.coerce`` rejects it with a clear message.
        """
        if self.kind == "dropdown" and self.spec.choices is not None:
            for choice in self.spec.choices:
                if str(choice) == raw:
                    return choice
        return raw

    def show(self, value: Any) -> None:
        """Show a Params value (from Python: viser fires on_update with client_id None)."""
        w = self.to_widget(value)
        if self.handle.value != w:
            self.handle.value = w


def widget_kind(spec: Spec) -> str:
    if spec.choices is None:
        return "slider"
    if set(spec.choices) <= {False, True} and all(isinstance(c, bool) for c in spec.choices):
        return "checkbox"
    return "dropdown"


def add_control(gui: viser.GuiApi, name: str, spec: Spec, value: Any) -> Control:
    """The widget for one SPECS entry, showing ``value``."""
    kind = widget_kind(spec)
    label = label_for(spec)
    hint = HINTS.get(name)
    if kind == "slider":
        assert spec.lo is not None and spec.hi is not None and spec.step is not None
        handle = gui.add_slider(
            label,
            min=float(spec.lo),
            max=float(spec.hi),
            step=float(spec.step),
            initial_value=float(value),
            hint=hint,
        )
    elif kind == "checkbox":
        handle = gui.add_checkbox(label, initial_value=bool(value), hint=hint)
    else:
        assert spec.choices is not None
        handle = gui.add_dropdown(
            label, [str(c) for c in spec.choices], initial_value=str(value), hint=hint
        )
    return Control(name, spec, kind, handle)


def add_controls(gui: viser.GuiApi, params: Params) -> dict[str, Control]:
    """A control for every SPECS entry, grouped in folders."""
    placed = {n for _, names in GROUPS for n in names}
    groups = list(GROUPS)
    rest = tuple(n for n in SPECS if n not in placed)
    if rest:
        groups.append(("More", rest))
    controls: dict[str, Control] = {}
    for title, names in groups:
        names = tuple(n for n in names if n in SPECS)
        if not names:
            continue
        with gui.add_folder(title):
            for name in names:
                controls[name] = add_control(gui, name, SPECS[name], getattr(params, name))
    return controls


# --------------------------------------------------------------------------- readouts
_STATUS_COLORS = {
    tm.TRACKING: "#2a9d8f",
    tm.CONVERGED: "#2a9d8f",
    tm.MARKS_LOST: "#e76f51",
    tm.NEAR_SINGULAR: "#d62828",
    tm.PAUSED: "#6c757d",
    tm.ERROR: "#9d0208",
}


def fmt(x: float, digits: int = 3) -> str:
    """A number for a readout: significant digits, '—' for NaN, '∞' for inf."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    if math.isinf(x):
        return "∞"
    if x == 0:
        return "0"
    return f"{x:.0f}" if 10**digits <= abs(x) < 1e5 else f"{x:.{digits}g}"


def fixed(x: float, decimals: int) -> str:
    """A number with fixed decimals, '—' for NaN."""
    if x is None or not math.isfinite(x):
        return "—" if x is None or math.isnan(x) else "∞"
    return f"{x:.{decimals}f}"


def time_constant(snap: tm.Telemetry, mu: float = MU) -> float:
    """The slowest mode's time constant under a transpose law (eqs. 15–16), in seconds.

    θ̇ = −K·J_dᵀ(ξ − ξ_d) makes direction i of J decay at the rate σᵢ² times the gain along
    it. The loop's K is the matrix k·(J_dᵀJ_d + μ²I)⁻¹ (``control.gain_matrix``), so the
    slowest rate is k·β²/(β² + μ²) with β = β_min(J_d): τ = (β² + μ²)/(k·β²), which is
    1/(K_eff·β²) with K_eff = k/μ² once β ≪ μ. NaN for the other laws.
    """
    p = snap.params
    if not p.law.startswith("transpose") or p.gain <= 0:
        return float("nan")
    beta = snap.beta_min_J_d
    if not np.isfinite(beta) or beta <= 0:
        return float("inf")
    return (beta * beta + mu * mu) / (p.gain * beta * beta)


def _notice_html(notice: str | None) -> str:
    if not notice:
        return ""
    return (
        "<div style='margin-top:3px;padding:2px 6px;background:#fff3cd;border-radius:4px;"
        f"font-size:0.8em' data-testid='notice'>{html.escape(notice)}</div>"
    )


def headline_html(snap: tm.Telemetry | None, notice: str | None = None) -> str:
    """β_min(J) in large type, the status chip, the status message and a recent notice
    (a refused or clamped value, a failed action)."""
    if snap is None:
        return (
            "<div style='padding:8px;color:#6c757d'>waiting for the servo loop…</div>"
            + _notice_html(notice)
        )
    status = snap.status
    color = _STATUS_COLORS.get(status, "#333")
    beta_color = "#d62828" if status == tm.NEAR_SINGULAR else "#1d3557"
    msg = html.escape(snap.message) if snap.message else "&nbsp;"
    return f"""
<div style="font-family:system-ui,sans-serif;line-height:1.15" data-testid="headline">
  <div style="display:flex;align-items:center;justify-content:space-between">
    <span style="font-size:0.9em;color:#555;white-space:nowrap"
      title="the smallest singular value of the stacked Jacobian J (eq. 12)"
      >β<sub>min</sub>(J)</span>
    <span data-testid="status" style="background:{color};color:white;border-radius:10px;
      padding:1px 9px;font-size:0.85em;font-weight:600;white-space:nowrap"
      >{html.escape(status)}</span>
  </div>
  <div data-testid="beta" style="font-size:2.8em;font-weight:800;color:{beta_color};
    font-variant-numeric:tabular-nums;letter-spacing:-0.02em">{fmt(snap.beta_min_J, 4)}</div>
  <div style="font-size:0.8em;color:{color};white-space:nowrap;overflow:hidden;
    text-overflow:ellipsis" title="{msg}">{msg}</div>
  {_notice_html(notice)}
</div>"""


def details_html(
    snap: tm.Telemetry | None,
    *,
    elbow_deg: float | None = None,
    near_mm: float = 5.0,
) -> str:
    """The other numbers: β_min(L), β_min(J_d), ER, errors, τ, cylinder distance, rates."""
    if snap is None:
        return ""
    rows = [
        ("β<sub>min</sub>(L) image Jacobian", fmt(snap.beta_min_L)),
        ("β<sub>min</sub>(J<sub>d</sub>) at the goal", fmt(snap.beta_min_J_d)),
        ("ER = 1/β<sub>min</sub>(J)", fmt(snap.ER)),
        ("image error (RMS)", f"{fixed(snap.image_error_px, 2)} px"),
        ("3D error |Δp|", f"{fixed(snap.position_error_norm_mm, 1)} mm"),
    ]
    tau = time_constant(snap)
    if not math.isnan(tau):
        rows.append(("slowest mode τ", f"{fmt(tau)} s"))
    if snap.params.marks == 3 and np.isfinite(snap.cylinder_distance_mm):
        d = snap.cylinder_distance_mm
        style = " style='color:#d62828;font-weight:700'" if abs(d) < near_mm else ""
        rows.append(("camera ↔ singular cylinder", f"<span{style}>{d:+.1f} mm</span>"))
    if elbow_deg is not None:
        rows.append(("camera-arm elbow θ<sub>2</sub>", f"{elbow_deg:+.1f}°"))
    rows.append(("loop rate · sim time", f"{snap.loop_hz:.0f} Hz · {snap.t:.1f} s"))
    table = "".join(
        f"<tr><td style='padding:0 6px 0 0;color:#555'>{k}</td>"
        f"<td style='text-align:right;font-variant-numeric:tabular-nums'>{v}</td></tr>"
        for k, v in rows
    )
    return f"""
<div style="font-family:system-ui,sans-serif;line-height:1.3" data-testid="details">
  <table style="width:100%;font-size:0.85em;border-collapse:collapse">{table}</table>
</div>"""


# --------------------------------------------------------------------------- plots
_X = uplot.Series(label="t (s)")
_SCALES = {"x": uplot.Scale(time=False)}


def _series(label: str, stroke: str, *, dash: Sequence[float] | None = None, width=1.5):
    s = uplot.Series(label=label, stroke=stroke, width=width)
    if dash:
        s["dash"] = tuple(dash)
    return s


def log10(x: np.ndarray, floor: float = 1e-9) -> np.ndarray:
    """log₁₀ for the β plots. uPlot's axis labels keep 3 decimals, so β = 4e-7 would read
    "0" on a linear axis; its logarithm reads −6.4. Exact zeros are floored (the notch
    stays visible), NaN stays NaN (a gap)."""
    x = np.asarray(x, dtype=float)
    with np.errstate(invalid="ignore"):
        return np.where(np.isnan(x), np.nan, np.log10(np.maximum(x, floor)))


def _tidy(x: np.ndarray, decimals: int) -> np.ndarray:
    """Round away float dust (1e-13 px) so uPlot's axis does not zoom into it."""
    return np.round(np.asarray(x, dtype=float), decimals) + 0.0


def _empty(k: int) -> tuple[np.ndarray, ...]:
    return tuple(np.zeros(2) for _ in range(k))


def finite_rows(*cols: np.ndarray) -> tuple[np.ndarray, ...]:
    """The rows where every column is finite.

    viser hands uPlot Float64Arrays, and uPlot's linear auto-range takes NaN as a number:
    one NaN (a mark lost for a frame) and the whole chart stays blank. Gaps therefore
    become straight lines instead.
    """
    ok = np.ones(len(cols[0]), bool)
    for c in cols:
        ok &= np.isfinite(c)
    return tuple(np.asarray(c)[ok] for c in cols)


def _feature_series(n: int) -> tuple[uplot.Series, ...]:
    out = [_X]
    for i in range(n):
        out.append(_series(f"u{i}", MARK_HEX[i]))
        out.append(_series(f"v{i}", MARK_HEX[i], dash=(5, 3)))
    return tuple(out)


class Plots:
    """The Plots tab: histories of β_min and the errors, and the β_min-vs-tilt curve.

    Every array sent is free of NaN (see ``finite_rows``); β is drawn as log₁₀ β because
    uPlot's axis labels keep three decimals.
    """

    def __init__(self, gui: viser.GuiApi, marks: int = 5) -> None:
        self.beta = gui.add_uplot(
            _empty(3),
            (
                _X,
                _series("log₁₀ β_min(J)", "#1d3557", width=2),
                _series("log₁₀ β_min(L)", "#8d99ae"),
            ),
            title="log₁₀ β_min over time",
            scales=_SCALES,
            aspect=1.6,
        )
        self.sweep = gui.add_uplot(
            _empty(4),
            (
                uplot.Series(label="tilt (°)"),
                _series("log₁₀ β_min(J_d)", "#1d3557", width=2),
                _series("log₁₀ β_min(L_d)", "#8d99ae", dash=(6, 3)),
                _series("now", "#d62828", width=2),
            ),
            title="β_min at the goal vs camera tilt (computing…)",
            scales=_SCALES,
            aspect=1.4,
        )
        self._marks = marks
        self.features = gui.add_uplot(
            _empty(1 + 2 * marks),
            _feature_series(marks),
            title="ξ − ξ_d per mark, left camera (px; dashed: v) cf. Figs. 5–7",
            scales=_SCALES,
            legend=uplot.Legend(show=False),
            aspect=1.6,
        )
        self.error3d = gui.add_uplot(
            _empty(4),
            (
                _X,
                _series("x", "#e63946"),
                _series("y", "#2a9d8f"),
                _series("z", "#457beb"),
            ),
            title="camera position error (mm) cf. Figs. 8–10",
            scales=_SCALES,
            aspect=1.6,
        )
        self.image_error = gui.add_uplot(
            _empty(2),
            (_X, _series("RMS image error (px)", "#f4a261", width=2)),
            title="image error",
            scales=_SCALES,
            aspect=2.2,
        )
        self._sweep_x: np.ndarray | None = None
        self._sweep_y: np.ndarray | None = None
        self._sweep_l: np.ndarray | None = None
        self._sweep_range: tuple[float, float] | None = None

    @staticmethod
    def _set(handle: Any, cols: tuple[np.ndarray, ...]) -> None:
        if len(cols[0]) >= 2:
            handle.data = cols

    def update_history(self, history: Sequence[tm.Telemetry], max_points: int = 300) -> None:
        """Redraw the time plots from ``history`` (oldest first). Call inside atomic()."""
        if len(history) < 2:
            return
        step = max(1, len(history) // max_points)
        h = history[::step]
        t = np.array([s.t for s in h])
        r = _tidy
        self._set(
            self.beta,
            finite_rows(
                t,
                log10(np.array([s.beta_min_J for s in h])),
                log10(np.array([s.beta_min_L for s in h])),
            ),
        )
        err = r(np.array([s.position_error_mm for s in h]), 3)
        self._set(self.error3d, finite_rows(t, err[:, 0], err[:, 1], err[:, 2]))
        self._set(self.image_error, finite_rows(t, r(np.array([s.image_error_px for s in h]), 3)))
        n = int(h[-1].params.marks)
        rows = [(s.t, s.xi["left"] - s.xi_d["left"]) for s in h if len(s.xi["left"]) == n]
        if n != self._marks:
            self.features.series = _feature_series(n)
            self._marks = n
        if len(rows) >= 2:
            tf = np.array([t_ for t_, _ in rows])
            e = r(np.stack([e_.reshape(-1) for _, e_ in rows]), 3)  # u0 v0 u1 v1 …
            self._set(self.features, finite_rows(tf, *e.T))
        else:
            self.features.data = _empty(1 + 2 * n)

    def set_sweep(
        self, tilts: np.ndarray, beta_J: np.ndarray, beta_L: np.ndarray, key: tuple
    ) -> None:
        marks, distance, features = key
        x, y, yl = finite_rows(
            np.asarray(tilts, float), log10(np.asarray(beta_J)), log10(np.asarray(beta_L))
        )
        self._sweep_x, self._sweep_y, self._sweep_l = x, y, yl
        self._key = key
        self.sweep.title = (
            f"β_min at the goal vs tilt: {marks} marks, {distance:.2f} m, features {features}"
        )
        if len(x) >= 2:
            lo = math.floor(2 * float(min(y.min(), yl.min()))) / 2 - 0.25
            hi = math.ceil(2 * float(max(y.max(), yl.max()))) / 2 + 0.25
            self._sweep_range = (lo, hi)
            # a locked y axis: the "now" cursor below dips out of it
            self.sweep.scales = {
                "x": uplot.Scale(time=False),
                "y": uplot.Scale(auto=False, range=(lo, hi)),
            }

    def sweep_pending(self, key: tuple) -> None:
        marks, _distance, _features = key
        self.sweep.title = f"β_min at the goal vs tilt: {marks} marks (computing…)"

    def mark_tilt(self, tilt: float) -> None:
        """Redraw the sweep with a vertical red cursor at the current tilt.

        uPlot's aligned data cannot hold a lone point without NaN elsewhere, so the
        cursor is a series that runs below the locked y range everywhere and rises to the
        top at three samples inserted at ``tilt`` (the curves are interpolated there).
        """
        x, y, yl, rng = self._sweep_x, self._sweep_y, self._sweep_l, self._sweep_range
        if x is None or y is None or yl is None or rng is None or len(x) < 2:
            return
        lo, hi = rng
        marks, distance, features = self._key
        if not x[0] <= tilt <= x[-1]:  # off the reachable curve: no cursor, no made-up value
            self.sweep.data = (x, y, yl, np.full(len(x), lo - 10.0))
            self.sweep.title = (
                f"log₁₀ β_min at the goal vs tilt: {marks} marks, {distance:.2f} m "
                f"({features}); now {tilt:+.2f}°: out of reach"
            )
            return
        i = int(np.searchsorted(x, tilt))
        X = np.insert(x, i, [tilt] * 3)
        Y = np.insert(y, i, [np.interp(tilt, x, y)] * 3)
        YL = np.insert(yl, i, [np.interp(tilt, x, yl)] * 3)
        now = np.full(len(X), lo - 10.0)
        now[i + 1] = hi
        self.sweep.data = (X, Y, YL, now)
        self.sweep.title = (
            f"log₁₀ β_min at the goal vs tilt: {marks} marks, {distance:.2f} m "
            f"({features}); now {tilt:+.2f}°: β_min(J_d) = {10 ** Y[i]:.2g}"
        )

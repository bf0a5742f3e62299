"""The command line: ``vsdemo serve | run | figures | bench``.

Exit codes: 0 for a completed command (a run that did not converge still completed), 2 for
bad arguments or a bad scene, with a message on stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from .params import (
    EXPERIMENTS,
    GAIN_PER_VISION_HZ,
    SPECS,
    ParamError,
    Params,
    default_gain,
    updated,
)
from .web import add_serve_arguments  # cheap: viser loads only when an app is built

#: Parameter names whose command-line flag differs from the name.
FLAGS = {"tilt_deg": "--tilt", "distance_m": "--distance"}


def _add_run_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--experiment", default="vertical-step", choices=list(EXPERIMENTS))
    p.add_argument("--scene", default="dual_arm", help="dual_arm, free_camera or a path to MJCF")
    p.add_argument("--marks", type=int, default=5, choices=SPECS["marks"].choices)
    p.add_argument("--law", default="transpose-desired", choices=SPECS["law"].choices)
    p.add_argument("--depth", default="stereo", choices=SPECS["depth"].choices)
    p.add_argument("--camera", default="analytic", choices=SPECS["camera"].choices)
    p.add_argument("--features", default=Params.features, choices=SPECS["features"].choices)
    p.add_argument("--gain", type=float, default=None, help="K (default: the law's default)")
    p.add_argument("--noise-px", type=float, default=0.0)
    p.add_argument("--tilt", type=float, default=Params.tilt_deg, help="viewing angle, degrees")
    p.add_argument("--distance", type=float, default=Params.distance_m, help="metres")
    p.add_argument("--vision-hz", type=float, default=Params.vision_hz)
    p.add_argument("--latency", action="store_true", help="act on one-frame-old images")
    p.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=None, help="write timeseries.csv and summary.json")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")


def params_from_args(args: argparse.Namespace) -> Params:
    """Build Params from CLI arguments; out-of-range numbers are refused, not clamped."""
    raw = {
        "marks": args.marks,
        "law": args.law,
        "depth": args.depth,
        "camera": args.camera,
        "features": args.features,
        "gain": default_gain(args.law) if args.gain is None else args.gain,
        "noise_px": args.noise_px,
        "tilt_deg": args.tilt,
        "distance_m": args.distance,
        "vision_hz": args.vision_hz,
        "latency": args.latency,
    }
    p = updated(Params(), **raw)
    for name, value in raw.items():
        if getattr(p, name) != value:
            spec = SPECS[name]
            flag = FLAGS.get(name, "--" + name.replace("_", "-"))
            hi = spec.hi
            if name == "gain":  # capped by the vision rate as well (params.updated)
                hi = min(hi, GAIN_PER_VISION_HZ * p.vision_hz)
            raise ParamError(f"{flag} {value} is outside [{spec.lo}, {hi}]")
    if args.seed < 0:
        raise ParamError(f"--seed must be a non-negative integer, got {args.seed}")
    return p


def check_duration(duration: float, flag: str = "--duration") -> None:
    """Step experiments move the plate at t = 1 s: a run must last past that."""
    from .experiments import STEP_AT_S

    if not STEP_AT_S < duration <= 3600:
        raise ParamError(
            f"{flag} must be in ({STEP_AT_S:g}, 3600] s (the step comes at t = {STEP_AT_S:g} s), "
            f"got {duration}"
        )


def check_out_dir(out: Path | None) -> None:
    """Fail before a long run, not after it, when results cannot be written."""
    if out is None:
        return
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".vsdemo-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ParamError(f"--out {out}: cannot write there ({exc.strerror or exc})") from None


def cmd_tilt_sweep(args: argparse.Namespace, params: Params) -> int:
    import numpy as np

    from .experiments import cylinder_angle_deg, tilt_sweep, write_atomic

    tilts = np.round(np.arange(SPECS["tilt_deg"].lo, SPECS["tilt_deg"].hi + 1e-9, 0.25), 2)
    result = {
        "experiment": "tilt-sweep",
        "scene": args.scene,
        "features": params.features,
        "distance_m": params.distance_m,
        "cylinder_tilt_deg": cylinder_angle_deg(params.distance_m),
        "tilt_deg": tilts.tolist(),
        "beta_min": {
            str(n): tilt_sweep(args.scene, n, params.distance_m, tilts, params.features).tolist()
            for n in (3, 4, 5)
        },
    }
    text = json.dumps(result)
    if args.out is not None:
        write_atomic(args.out / "summary.json", text + "\n")
    if args.json:
        print(text)
    else:
        i = int(np.argmin(np.abs(tilts - params.tilt_deg)))
        print(
            f"tilt-sweep ({params.features} camera features): singular cylinder at "
            f"±{result['cylinder_tilt_deg']:.3f}°; at {tilts[i]:+.2f}° β_min(J_d) = "
            + ", ".join(f"{n} marks {result['beta_min'][str(n)][i]:.2e}" for n in (3, 4, 5))
        )
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from .experiments import run_experiment, write_outputs

    params = params_from_args(args)
    check_out_dir(args.out)
    if args.experiment == "tilt-sweep":
        return cmd_tilt_sweep(args, params)
    check_duration(args.duration)
    show = not args.json and args.duration > 3

    def progress(frac: float) -> None:
        print(f"\r  {100 * frac:3.0f}%", end="", file=sys.stderr, flush=True)

    result = run_experiment(
        args.experiment,
        params,
        duration=args.duration,
        seed=args.seed,
        scene=args.scene,
        progress=progress if show else None,
    )
    if show:
        print("\r", end="", file=sys.stderr)
    if args.out is not None:
        write_outputs(result, args.out)
    s = result.summary
    if args.json:
        print(json.dumps(s))
    else:
        settle = "never" if s["settle_time_s"] is None else f"{s['settle_time_s']:.2f} s"
        print(
            f"{s['experiment']} · {s['marks']} marks · {s['law']} · depth {s['depth']} · "
            f"{s['camera']}: settle {settle}, final 3D error {s['final_position_error_mm']:.2f} mm "
            f"(max {s['max_position_error_mm']:.1f}), "
            f"image error {s['final_image_error_px']:.2f} px, "
            f"β_min(J_d) {s['beta_min_desired']:.4f}, {s['loop_rate_hz']:.0f} Hz, "
            f"{s['real_time_factor']:.1f}× real time"
        )
    return 0


def cmd_figures(args: argparse.Namespace) -> int:
    from .figures import make_figures

    check_duration(args.duration)
    check_out_dir(args.out)
    for path in make_figures(args.out, camera=args.camera, duration=args.duration):
        print(path)
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from .bench import format_bench, run_bench

    result = run_bench(seconds=args.seconds)
    print(json.dumps(result) if args.json else format_bench(result))
    return 0


def cmd_serve(args: argparse.Namespace) -> int:
    from .web import run

    return run(args)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vsdemo", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    serve = sub.add_parser("serve", help="the browser app (same as python app.py)")
    add_serve_arguments(serve)
    serve.set_defaults(func=cmd_serve)
    run = sub.add_parser("run", help="run an experiment headless")
    _add_run_arguments(run)
    run.set_defaults(func=cmd_run)
    fig = sub.add_parser("figures", help="PNG figures reproducing the paper's Figs. 5–10")
    fig.add_argument("--out", type=Path, required=True)
    fig.add_argument("--camera", default="analytic", choices=SPECS["camera"].choices)
    fig.add_argument("--duration", type=float, default=30.0)
    fig.set_defaults(func=cmd_figures)
    bench = sub.add_parser("bench", help="median stage timings and loop rates")
    bench.add_argument("--json", action="store_true")
    bench.add_argument("--seconds", type=float, default=3.0, help="simulated seconds per mode")
    bench.set_defaults(func=cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    from .plant import SceneError

    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (SceneError, ParamError) as exc:
        print(f"vsdemo: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    raise SystemExit(main())

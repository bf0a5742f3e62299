"""The web app: a viser server, one shared Session, and a UI update thread; plus ``main``.

``python app.py`` and ``vsdemo serve`` both end up in ``main(argv)``.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import signal
import socket
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

from ..params import SPECS, ParamError, Params

log = logging.getLogger(__name__)

#: The UI update thread's rate. Camera images go out on every tick that has a new frame.
UI_HZ = 20.0


class WebApp:
    """The browser UI of one running ServoLoop.

    Creates the viser server (``port=0`` gives an ephemeral port), builds the GUI and 3D
    scene, and runs a UI thread that reads ``loop.snapshot()`` at ``UI_HZ``. The loop is
    not started or stopped here: its owner does that.
    """

    def __init__(
        self,
        loop: Any,
        host: str = "127.0.0.1",
        port: int = 8080,
        *,
        verbose: bool = False,
        ui_hz: float = UI_HZ,
        use_mjviser: bool = True,
        sweep: Any = "default",
    ) -> None:
        import viser

        from .session import Session

        if sweep == "default":
            from .sweep import beta_sweep

            sweep = beta_sweep
        self.loop = loop
        self.host = host
        self.server = viser.ViserServer(host=host, port=port, verbose=verbose)
        try:
            self.session = Session(self.server, loop, sweep=sweep, use_mjviser=use_mjviser)
        except Exception:
            self.server.stop()
            raise
        self._period = 1.0 / ui_hz
        self._stop = threading.Event()
        self.error: str | None = None
        self._thread = threading.Thread(target=self._run, name="vsdemo-ui", daemon=True)
        self._thread.start()

    @property
    def port(self) -> int:
        """The port actually bound (viser moves on silently when the one asked for is busy)."""
        return self.server.get_port()

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.host in ("0.0.0.0", "", "::") else self.host
        return f"http://{host}:{self.port}"

    def _run(self) -> None:
        k = 0
        next_t = time.perf_counter()
        while not self._stop.is_set():
            try:
                self.session.tick(k)
                self.error = None
            except Exception as exc:  # keep the UI alive; show the problem
                if self.error is None:
                    log.exception("UI update failed")
                self.error = f"{type(exc).__name__}: {exc}"
                self.session.notify(f"UI update failed: {self.error}")
            k += 1
            next_t += self._period
            delay = next_t - time.perf_counter()
            if delay < -self._period:  # fell behind (a stall): skip, do not burst
                next_t = time.perf_counter()
            self._stop.wait(max(0.0, delay))

    def close(self, timeout: float = 1.0) -> None:
        """Stop the UI thread and the server (not the loop)."""
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout)
        self.session.close()
        self.server.stop()

    def __enter__(self) -> WebApp:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# --------------------------------------------------------------------------- CLI
def add_serve_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options of ``python app.py`` / ``vsdemo serve``."""
    parser.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind; 127.0.0.1 (default) is this machine only, "
        "0.0.0.0 shares the app with the class on the local network",
    )
    parser.add_argument(
        "--port", type=int, default=8080, help="port (the next free one is used if busy)"
    )
    parser.add_argument(
        "--scene", default="dual_arm", help="dual_arm, free_camera or a path to an MJCF file"
    )
    parser.add_argument(
        "--camera",
        default="rendered",  # the real pipeline; the loop falls back to analytic without GL
        choices=[str(c) for c in SPECS["camera"].choices or ()],
        help="rendered: MuJoCo images + OpenCV detection; analytic: exact projection (faster)",
    )
    parser.add_argument("--marks", type=int, default=Params.marks, choices=SPECS["marks"].choices)
    return parser


def lan_addresses() -> list[str]:
    """This machine's non-loopback IPv4 addresses, from local interfaces only (no traffic).

    A UDP ``connect`` sends no packet; it only asks the kernel which source address it
    would route from.
    """
    found: list[str] = []
    with contextlib.suppress(OSError):
        for info in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET):
            found.append(str(info[4][0]))
    for probe in ("10.255.255.255", "192.168.255.255", "172.31.255.255"):
        with contextlib.suppress(OSError), socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect((probe, 1))
            found.append(s.getsockname()[0])
    out: list[str] = []
    for a in found:
        if not a.startswith("127.") and a != "0.0.0.0" and a not in out:
            out.append(a)
    return out


def _scene_error_types() -> tuple[type[BaseException], ...]:
    types: list[type[BaseException]] = [ValueError, OSError]
    try:
        from ..plant import SceneError

        types.insert(0, SceneError)
    except ImportError:
        pass
    return tuple(types)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the app until Ctrl-C. Returns the exit code (2 for a bad scene or option)."""
    parser = argparse.ArgumentParser(
        prog="app.py", description="vsdemo: a browser app teaching image-based visual servoing"
    )
    add_serve_arguments(parser)
    return run(parser.parse_args(None if argv is None else list(argv)))


def run(args: argparse.Namespace) -> int:
    """``main`` for arguments already parsed by a parser that ``add_serve_arguments`` set
    up (e.g. the ``vsdemo serve`` subcommand)."""
    if not 0 <= args.port <= 65535:
        print(f"error: --port {args.port} is not a port number", file=sys.stderr)
        return 2
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")

    from ..loop import ServoLoop

    try:
        params = Params(camera=args.camera, marks=args.marks)
    except ParamError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        loop = ServoLoop(args.scene, params)
    except _scene_error_types() as exc:
        msg = str(exc)
        if args.scene not in msg:
            msg = f"{msg} (scene {args.scene!r})"
        print(f"error: cannot load scene {args.scene!r}: {msg}", file=sys.stderr)
        return 2

    app: WebApp | None = None
    stop = threading.Event()
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    in_main = threading.current_thread() is threading.main_thread()

    def on_signal(signum: int, frame: Any) -> None:
        stop.set()

    try:
        loop.start()
        app = WebApp(loop, host=args.host, port=args.port)
        print(f"vsdemo is running at {app.url}  (scene {loop.scene_path.name}, Ctrl-C to stop)")
        if args.host in ("0.0.0.0", "", "::"):
            addrs = lan_addresses()
            if addrs:
                print("Students on the same network can open:")
                for a in addrs:
                    print(f"    http://{a}:{app.port}")
            else:
                print("No LAN address found: is this machine on a network?")
        elif not args.host.startswith("127.") and args.host != "localhost":
            print(f"Bound to {args.host}; others reach it at http://{args.host}:{app.port}")
        sys.stdout.flush()
        if in_main:
            signal.signal(signal.SIGINT, on_signal)
            signal.signal(signal.SIGTERM, on_signal)
        while not stop.wait(0.25):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        t0 = time.perf_counter()
        if in_main:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        loop.stop(timeout=1.0)  # its thread closes its renderer
        if app is not None:
            app.close(timeout=0.5)
        print(f"stopped in {time.perf_counter() - t0:.2f} s", file=sys.stderr)
    return 0

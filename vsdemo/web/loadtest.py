"""Does a classroom of clients slow the servo loop? And a client that speaks the wire protocol.

``python -m vsdemo.web.loadtest [--clients 30] [--seconds 10]`` starts a loop and the app
on an ephemeral port, measures the loop rate with no clients, then with N websocket clients
connected, and prints both (medians of ``Telemetry.loop_hz``, DESIGN §3) plus the UI rates.

The clients run in a **separate process**: in the browser they are other machines, and in
this process they would compete with the server for the GIL and measure themselves. Each
client speaks viser's protocol (subprotocol ``viser-v<version>``), receives every message
the server sends and discards it.

``WireClient`` is the same protocol from a thread, for tests: it can also send the
``GuiUpdateMessage`` a browser sends when a widget changes, including values a well-behaved
browser never would.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import resource
import statistics
import subprocess
import sys
import threading
import time
from typing import Any

import msgspec


def subprotocol() -> str:
    import viser

    return f"viser-v{viser.__version__}"


def camera_message() -> bytes:
    """The ``ViewerCameraMessage`` a browser sends on connecting (and when its view moves)."""
    return msgspec.msgpack.encode(
        {
            "type": "ViewerCameraMessage",
            "wxyz": (1.0, 0.0, 0.0, 0.0),
            "position": (3.0, 3.0, 3.0),
            "fov": 1.0,
            "near": 0.01,
            "far": 100.0,
            "image_height": 800,
            "image_width": 1280,
            "look_at": (0.0, 0.0, 0.0),
            "up_direction": (0.0, 0.0, 1.0),
        }
    )


class WireClient:
    """A minimal viser websocket client in a background thread (for tests and scripts)."""

    def __init__(self, port: int, host: str = "127.0.0.1", timeout: float = 10.0) -> None:
        from websockets.sync.client import connect

        self.ws = connect(
            f"ws://{host}:{port}",
            subprotocols=[subprotocol()],  # type: ignore[list-item]
            open_timeout=timeout,
            max_size=None,
        )
        self.received = 0
        self.bytes = 0
        self._closed = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        # viser counts a client as connected (and runs its GUI callbacks) only after the
        # first camera message, which every browser sends at once.
        self.ws.send(camera_message())

    def _read(self) -> None:
        try:
            for msg in self.ws:
                self.received += 1
                self.bytes += len(msg)
        except Exception:
            pass
        finally:
            self._closed.set()

    def send_gui_update(self, uuid: str, **updates: Any) -> None:
        """Send what a browser sends when a widget changes: ``GuiUpdateMessage``."""
        self.ws.send(
            msgspec.msgpack.encode({"type": "GuiUpdateMessage", "uuid": uuid, "updates": updates})
        )

    def close(self) -> None:
        self.ws.close()
        self._reader.join(2.0)


# --------------------------------------------------------------------------- load test
async def _client(url: str, until: float, counts: list[int]) -> None:
    import websockets

    async with websockets.connect(url, subprotocols=[subprotocol()], max_size=None) as ws:
        await ws.send(camera_message())
        while True:
            left = until - time.monotonic()
            if left <= 0:
                return
            try:
                msg = await asyncio.wait_for(ws.recv(), timeout=left)
            except asyncio.TimeoutError:
                return
            counts[0] += 1
            counts[1] += len(msg)


async def _clients(url: str, n: int, seconds: float) -> dict[str, float]:
    until = time.monotonic() + seconds
    counts = [[0, 0] for _ in range(n)]
    results = await asyncio.gather(
        *(_client(url, until, c) for c in counts), return_exceptions=True
    )
    failed = sum(isinstance(r, BaseException) for r in results)
    return {
        "clients": n,
        "failed": failed,
        "messages": sum(c[0] for c in counts),
        "MB_per_s": sum(c[1] for c in counts) / seconds / 1e6,
    }


def run_clients(url: str, n: int, seconds: float) -> dict[str, float]:
    """Connect ``n`` clients to ``url`` for ``seconds``; what they received."""
    return asyncio.run(_clients(url, n, seconds))


def _sample(loop: Any, app: Any, seconds: float) -> dict[str, float]:
    hz: list[float] = []
    rtf: list[float] = []
    r0 = (app.session.rates.ticks, app.session.rates.images, time.perf_counter())
    t_end = time.perf_counter() + seconds
    while time.perf_counter() < t_end:
        time.sleep(0.25)
        snap = loop.snapshot()
        if snap is not None:
            hz.append(snap.loop_hz)
            rtf.append(snap.real_time_factor)
    r1 = (app.session.rates.ticks, app.session.rates.images, time.perf_counter())
    dt = r1[2] - r0[2]
    return {
        "loop_hz_median": statistics.median(hz) if hz else float("nan"),
        "loop_hz_min": min(hz) if hz else float("nan"),
        "ui_hz": (r1[0] - r0[0]) / dt,
        "image_fps": (r1[1] - r0[1]) / dt,
    }


def measure(
    clients: int = 30,
    seconds: float = 10.0,
    camera: str = "analytic",
    scene: str = "dual_arm",
    vision_hz: float = 30.0,
) -> dict[str, Any]:
    """Loop and UI rates with 0 and with ``clients`` connected clients.

    The loop runs in real time, so at the default 30 Hz it has headroom; ``vision_hz=120``
    asks for more than this machine can do and shows whether the clients eat into it.
    """
    from ..loop import ServoLoop
    from ..params import Params
    from .server import WebApp

    loop = ServoLoop(scene, Params(camera=camera, vision_hz=vision_hz))
    loop.start()
    app = WebApp(loop, port=0)
    try:
        time.sleep(2.0)  # warm up: first frames, the tilt sweep
        idle = _sample(loop, app, seconds)
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "vsdemo.web.loadtest",
                "--connect",
                f"ws://127.0.0.1:{app.port}",
                "--clients",
                str(clients),
                "--seconds",
                str(seconds + 3.0),
            ],
            stdout=subprocess.PIPE,
            text=True,
        )
        time.sleep(2.5)  # let them connect and receive the initial scene
        loaded = _sample(loop, app, seconds)
        out, _ = proc.communicate(timeout=seconds + 30)
        received = json.loads(out.strip().splitlines()[-1]) if out.strip() else {}
        # The clients share this machine's cores (in class they are other machines): say
        # how much CPU they took, so a drop in loop rate can be read against it.
        child = resource.getrusage(resource.RUSAGE_CHILDREN)
        received["client_cpu_cores"] = (child.ru_utime + child.ru_stime) / (seconds + 3.0)
        return {
            "camera": camera,
            "vision_hz": loop.params.vision_hz,
            "idle": idle,
            "loaded": loaded,
            "clients": received,
        }
    finally:
        loop.stop()
        app.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clients", type=int, default=30)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--camera", default="analytic", choices=["analytic", "rendered"])
    ap.add_argument("--vision-hz", type=float, default=30.0, help="the loop's vision rate")
    ap.add_argument("--connect", help=argparse.SUPPRESS)  # the client-side subprocess
    args = ap.parse_args(argv)
    if not 0 <= args.clients <= 500 or not 0 < args.seconds <= 600:
        print("error: --clients must be in [0, 500] and --seconds in (0, 600]", file=sys.stderr)
        return 2
    if args.connect:
        print(json.dumps(run_clients(args.connect, args.clients, args.seconds)))
        return 0
    result = measure(args.clients, args.seconds, args.camera, vision_hz=args.vision_hz)
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

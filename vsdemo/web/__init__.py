"""The browser app (viser): 3D mirror, camera images with overlays, controls, plots, lessons.

- ``main(argv)``: what ``python app.py`` and ``vsdemo serve`` run.
- ``add_serve_arguments(parser)``: its command-line options; ``run(args)`` runs the app
  from arguments parsed with them (a CLI subcommand).
- ``WebApp(loop, host, port)``: the server, one shared ``Session`` and the UI thread.

Importing this package is cheap; viser, MuJoCo and the loop load when an app is built.
"""

from __future__ import annotations

from .server import WebApp, add_serve_arguments, lan_addresses, main, run

__all__ = ["WebApp", "add_serve_arguments", "lan_addresses", "main", "run"]

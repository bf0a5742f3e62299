"""Launch the vsdemo web app: ``python app.py [--host 127.0.0.1] [--port 8080] [--scene ...]``."""

import sys

from vsdemo.web import main

if __name__ == "__main__":
    sys.exit(main())

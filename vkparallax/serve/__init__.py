"""`vkparallax serve`: the interactive lab of `view` in a browser, rendered on this machine by
the same compute shader -- for the headless server, reached over SSH.

- `app`: the aiohttp application (page, static files, WebSocket) and `Server`.
- `access`: binding rules, the token, Host/Origin checks.
- `session`: one client: its `Controls` (view's keys and mouse), latest-wins frames,
  JPEG while moving and PNG once settled, Download PNG.
- `renderloop`: the one Renderer, on its own thread, sharing it among the sessions by their
  recent render time.
- `costs`: a frame's cost predicted from the frames measured here (the time budget).
- `protocol`: the client messages and their checks; the binary frame format.
- `catalog`: the materials a client may pick, and the `render` command line of a frame.
- `encode`: Pillow encoding of frames.
- `background`: a Server on a thread of its own (tests, tools).
- `static/`: the page (HTML/JS/CSS, no build step, nothing fetched from elsewhere).
"""

from __future__ import annotations

from .app import ServeOptions, Server
from .background import BackgroundServer
from .catalog import Catalog

__all__ = ["BackgroundServer", "Catalog", "ServeOptions", "Server"]

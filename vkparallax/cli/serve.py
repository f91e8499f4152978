"""`vkparallax serve`: the interactive lab in a browser (vkparallax.serve), with every scene,
material, method and device flag of `render` as the starting scene. This module only parses
the flags, builds the material catalog and runs the server until a signal stops it."""

from __future__ import annotations

import argparse
import asyncio
import os
import re
import signal
import sys
from typing import TYPE_CHECKING

from .. import status, textures
from ..errors import UsageError
from ..flags import add_pass_option
from .common import (
    add_device_arguments,
    add_scene_arguments,
    given_scene,
    material_choices,
    number_in,
    positive_int,
)

if TYPE_CHECKING:
    from ..scene import Scene
    from ..serve import Catalog, ServeOptions
    from ..textures.material import Material

NAME = "serve"
HELP = "the interactive lab in a browser: a web page rendered on this machine (no display)"
OUTPUT = (
    "Output: the address to open ('open URL') goes to stdout; the device, notes and 'stopped "
    "by' go to stderr (-q: none)."
)

_TOKEN = re.compile(r"^[A-Za-z0-9._~-]{8,200}$")


_port = number_in(0, 65535, integer=True, what="0: any free port")


def _token(text: str) -> str:
    if not _TOKEN.match(text):
        raise argparse.ArgumentTypeError(
            "expected 8-200 characters of A-Z a-z 0-9 . _ ~ - (it goes into the URL)"
        )
    return text


_settle_ms = number_in(0, 60_000, what="milliseconds")
_budget = number_in(1, 10**12, integer=True, what="sample-pixels per frame")
_budget_ms = number_in(1, 3_600_000, what="milliseconds of render time per frame")
_idle_s = number_in(0.01, 3600, what="seconds")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to listen on; anything but loopback warns and needs the token",
    )
    p.add_argument("--port", type=_port, default=8000, help="TCP port (0: any free port)")
    p.add_argument(
        "--token",
        type=_token,
        default=None,
        help="require ?token=TOKEN on the page and the WebSocket (default: none on loopback, "
        "a random one printed in the URL otherwise)",
    )
    p.add_argument(
        "--max-clients",
        type=positive_int,
        default=4,
        metavar="N",
        help="browser pages served at once, each with its own scene; the next one is told so",
    )
    p.add_argument(
        "--settle-ms",
        type=_settle_ms,
        default=150.0,
        metavar="MS",
        help="frames are JPEG/WebP while the scene changes and lossless PNG once it has not "
        "changed for this long",
    )
    p.add_argument(
        "--live-format",
        choices=("jpeg", "webp"),
        default="jpeg",
        help="encoding of frames while the scene changes",
    )
    p.add_argument(
        "--frame-budget-ms",
        type=_budget_ms,
        default=None,
        metavar="MS",
        help="the longest one client's frame may be predicted to take on the render thread, "
        "from the frames measured on this machine; a frame over it is refused with a message "
        "to that client (default: 500)",
    )
    p.add_argument(
        "--frame-budget",
        type=_budget,
        default=None,
        metavar="N",
        help="also cap a frame at N sample-pixels: width x height x samples a pixel (x2 with "
        "shadows), whatever its measured cost (default: no cap; --frame-budget-ms bounds time)",
    )
    p.add_argument(
        "--idle-timeout",
        type=_idle_s,
        default=10.0,
        metavar="S",
        help="close an HTTP connection that has not sent a whole request within this many "
        "seconds (half-open or trickling connections), or sits idle between requests",
    )
    p.add_argument(
        "--grid", action="store_true", help="start in the 2x2 mode grid (each cell half --size)"
    )
    add_pass_option(p, "a page's pass control (A) changes it, its URL's ?pass=NAME starts it")
    add_device_arguments(p)
    add_scene_arguments(p)
    p.epilog = "--size is the frame size the page starts with."


def catalog_from_args(args: argparse.Namespace) -> Catalog:
    """The Catalog of materials a client may pick, from the material flags."""
    from ..serve import Catalog

    names, start, first = material_choices(args)
    builtin = textures.builtin_names()
    flags = [["--material", n] for n in names]
    derive = None
    if start >= len(builtin):  # the material given by flags
        if names[start] in builtin:  # a folder named like a built-in: keep names unique
            names[start] += "-user"
        if args.material is not None:
            flags[start] = ["--material", os.path.abspath(args.material)]
        else:
            f: list[str] = []
            for flag, path in (
                ("--color", args.color),
                ("--normal", args.normal),
                ("--height", args.height),
            ):
                if path is not None:
                    f += [flag, os.path.abspath(path)]
            if args.normal_convention != "directx":
                f += ["--normal-convention", args.normal_convention]
            if args.invert_height:
                f.append("--invert-height")
            flags[start] = f
            if args.height is not None and args.normal is None:

                def derive(height_scale: float) -> Material:  # normals follow the height scale
                    return textures.material_from_files(
                        color=args.color,
                        height=args.height,
                        normal_convention=args.normal_convention,
                        invert_height=args.invert_height,
                        height_scale=height_scale,
                        name=first.name,
                    )

    return Catalog(names, start, first, given_scene(args), flags, derive=derive)


def options_from_args(args: argparse.Namespace) -> ServeOptions:
    """ServeOptions from the flags (the frame size checked against the server's cap)."""
    from ..serve import ServeOptions
    from ..serve.costs import FRAME_BUDGET_MS
    from ..serve.protocol import ProtocolError, check_pixels

    size = tuple(args.size) if args.size is not None else (800, 600)
    if args.grid and args.shown != "image":
        raise UsageError(
            f"bad value --pass {args.shown} with --grid: a pass is one render's; expected no --grid"
        )
    try:
        check_pixels(*size)
    except ProtocolError as e:
        raise UsageError(f"bad value --size: {e}") from None
    return ServeOptions(
        host=args.host,
        port=args.port,
        token=args.token,
        max_clients=args.max_clients,
        settle_s=args.settle_ms / 1e3,
        live_format=args.live_format,
        size=size,
        grid=args.grid,
        device=args.device,
        validate=args.validate,
        frame_budget=args.frame_budget,
        frame_budget_ms=FRAME_BUDGET_MS if args.frame_budget_ms is None else args.frame_budget_ms,
        idle_timeout_s=args.idle_timeout,
        shown=args.shown,
    )


def run(args: argparse.Namespace) -> int:
    options = options_from_args(args)
    catalog = catalog_from_args(args)
    scene = catalog.base_scene(catalog.start)  # scene errors before anything listens
    _check_budget(scene, options)
    _check_environment(scene)
    return asyncio.run(_serve(options, catalog))


def _check_budget(scene: Scene, options: ServeOptions) -> None:
    """UsageError when the starting frame alone is over --frame-budget-ms (predicted before
    anything was measured: costs.PRIOR_S) or --frame-budget."""
    from ..serve.costs import CostModel
    from ..serve.protocol import ProtocolError

    w, h = options.size
    try:
        CostModel().check(
            [scene.replace(width=w, height=h)], options.frame_budget_ms, options.frame_budget
        )
    except ProtocolError as e:
        raise UsageError(f"bad starting scene: {e}") from None


def _check_environment(scene: Scene) -> None:
    """A file --environment is read and prefiltered (once: the clients then share it) before
    anything listens, whatever the starting shading (a client may turn pbr on): a missing or
    broken file is render's one line and exit 2, not an error for every client."""
    from ..environment import environment_stack
    from ..environment.procedural import BUILTIN

    if scene.environment != "none" and scene.environment not in BUILTIN:
        environment_stack(scene.environment)


def _say(text: str, err: bool = False) -> None:
    if err and status.quiet():
        return
    print(f"vkparallax serve: {text}", file=sys.stderr if err else sys.stdout, flush=True)


async def _serve(options: ServeOptions, catalog: Catalog) -> int:
    """Listen until SIGINT/SIGTERM/SIGHUP; close every client and the device; 128 + signal."""
    from ..serve import Server

    server = Server(options, catalog)
    await server.start()
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    got: list[int] = []
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    # an ignored SIGHUP (nohup) or SIGINT (a background job) stays ignored, as elsewhere
    signals = [s for s, h in previous.items() if h is not signal.SIG_IGN or s == signal.SIGTERM]

    def stopped(s: int) -> None:
        got.append(s)
        stop.set()

    for s in signals:
        loop.add_signal_handler(s, stopped, s)
    try:
        if server.warning:
            _say(server.warning, err=True)
        _say(f"open {server.url}")
        o = server.options
        _say(
            f"{server.renderloop.device_name}; at most {o.max_clients} client(s); Ctrl-C stops",
            err=True,
        )
        if not server.access.public:
            _say(
                f"from another machine: ssh -L {server.port}:localhost:{server.port} THIS-HOST, "
                f"then open http://localhost:{server.port}/ there",
                err=True,
            )
        await stop.wait()
    finally:
        try:
            await server.stop()  # (a second signal meanwhile only sets `stop` again)
        finally:
            for s in signals:  # asyncio leaves SIG_DFL behind: put back what was there
                loop.remove_signal_handler(s)
                if previous[s] is not None:
                    signal.signal(s, previous[s])
    signum = got[0] if got else signal.SIGINT
    _say(f"stopped by {signal.Signals(signum).name}", err=True)
    return 128 + int(signum)

"""Command line: `vkparallax SUBCOMMAND ...`. Each subcommand is one module in this package
exposing NAME, HELP, add_arguments(parser) and run(args) -> int. Errors become one line on
stderr and an exit code (2 usage, 1 otherwise); --debug shows the traceback instead."""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from .. import signals
from ..errors import VkParallaxError

SUBCOMMANDS = [
    "render",
    "preview",
    "animate",
    "batch",
    "serve",
    "view",
    "bench",
    "bake",
    "compare",
    "devices",
    "materials",
]


class _Help(argparse.ArgumentDefaultsHelpFormatter):
    """Shows a default only where there is one to show (scene flags say theirs in the text:
    their argparse default is None, 'not given')."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.default is None or action.default is False or "(default" in (action.help or ""):
            return action.help or ""
        return super()._get_help_string(action)


def build_parser() -> argparse.ArgumentParser:
    """The full parser, one sub-parser per available subcommand module."""
    from .. import __version__
    from ..flags import ArgumentParser as _Parser  # imported after main() installed signals

    p = _Parser(
        prog="vkparallax",
        description="Bump and parallax occlusion mapping as a Vulkan compute shader, on "
        "lavapipe (CPU) or any GPU. `vkparallax COMMAND --help` lists a command's flags.",
    )
    p.add_argument("--version", action="version", version=f"vkparallax {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in SUBCOMMANDS:
        try:
            mod = importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as e:
            if e.name == f"{__name__}.{name}":
                continue  # subcommand not built yet
            raise
        sp = sub.add_parser(
            mod.NAME,
            help=mod.HELP,
            description=mod.HELP,
            formatter_class=_Help,
        )
        sp.add_argument("--debug", action="store_true", help="show tracebacks on errors")
        mod.add_arguments(sp)
        sp.set_defaults(_run=mod.run)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of `vkparallax` and `python -m vkparallax`; returns the exit code."""
    argv = sys.argv[1:] if argv is None else argv
    debug = "--debug" in argv
    signals.install()
    try:
        # The imports under a stop signal held: a KeyboardInterrupt raised inside a C
        # extension's import comes out as its ImportError (numpy: "PyCapsule_Import could not
        # import module 'datetime'"), an internal error instead of "interrupted".
        with signals.held():
            parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "_run", None):
            parser.print_help()
            return 2
        return int(args._run(args) or 0)
    except VkParallaxError as e:
        if debug:
            raise
        print(f"vkparallax: error: {_message(e)}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt as e:
        print(f"vkparallax: {signals.name(e)}", file=sys.stderr)
        return signals.exit_code(e)
    except BrokenPipeError:
        # `vkparallax bench | head -1`: the reader left; stop quietly, as Unix tools do.
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except OSError:
            pass
        return 141
    except Exception as e:  # a bug: still one line unless --debug
        if debug:
            raise
        print(
            f"vkparallax: internal error: {type(e).__name__}: {e} (run with --debug for "
            "the traceback)",
            file=sys.stderr,
        )
        return 1


def _message(e: Exception) -> str:
    """One line: a message that already starts with our prefix loses it (no doubling)."""
    text = " ".join(str(e).split())
    for prefix in ("vkparallax: error: ", "vkparallax: "):
        if text.startswith(prefix):
            text = text[len(prefix) :]
    return text

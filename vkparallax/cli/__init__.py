"""Command line: `vkparallax SUBCOMMAND ...`. Each subcommand is one module in this package
exposing NAME, HELP, OUTPUT (its --help epilog: what goes to stdout, what to stderr, its exit
codes), add_arguments(parser) and run(args) -> int. Every parser is built here, through
vkparallax.flags.ArgumentParser, so the conventions of docs/cli.md hold for every flag any
module adds: no prefix matching, "did you mean", -q/-v, one error prefix. Errors become one
line on stderr, `vkparallax: error: ...`, and an exit code (2 usage, 1 otherwise); --debug
shows the traceback instead."""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
import threading
import time
from typing import TYPE_CHECKING, NoReturn

from .. import __version__, signals, status
from ..errors import VkParallaxError

if TYPE_CHECKING:
    from ..flags import ArgumentParser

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
    """Shows a default only where there is one to show and in words that are true: none for
    a switch (store_true/store_false/count: the default is leaving it out), `(default: --x)`
    or `(default: --no-x)` for an --x/--no-x pair, none where the help says its own (scene
    flags: their argparse default is None, 'not given')."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if isinstance(action, argparse.BooleanOptionalAction):
            text = text.replace(" (default: %(default)s)", "")
            if isinstance(action.default, bool) and "(default" not in text:
                on, off = action.option_strings[0], action.option_strings[-1]
                text += f" (default: {on if action.default else off})"
            return text
        if action.nargs == 0 or action.default is None or "(default" in text:
            return text
        return super()._get_help_string(action) or ""  # (called only where help is set)


def build_parser(only: str | None = None) -> ArgumentParser:
    """The full parser, one sub-parser per available subcommand module; with `only` (a
    name of SUBCOMMANDS) that one alone: a command line naming its command imports no other
    command's module (`render` does not pay for animate's, serve's or bench's imports:
    docs/performance.md §7)."""
    from ..flags import ArgumentParser as _Parser  # imported after main() installed signals
    from ..flags import add_verbosity_arguments

    p = _Parser(
        prog="vkparallax",
        description="Bump and parallax occlusion mapping as a Vulkan compute shader, on "
        "lavapipe (CPU) or any GPU. `vkparallax COMMAND --help` lists a command's flags.",
        epilog=CONVENTIONS,
        formatter_class=_Help,
    )
    p.add_argument("--version", action="version", version=f"vkparallax {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in [only] if only in SUBCOMMANDS else SUBCOMMANDS:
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
        add_verbosity_arguments(sp)
        mod.add_arguments(sp)
        sp.epilog = " ".join(t for t in (sp.epilog, getattr(mod, "OUTPUT", None)) if t)
        sp.set_defaults(_run=mod.run)
    return p


CONVENTIONS = (
    "Every command: results on stdout, status (wrote FILE, progress) on stderr; -q drops "
    "the status, -v adds detail; errors are one line 'vkparallax: error: ...' with exit "
    "code 2 (usage) or 1; flags are never matched by a prefix of their name. See docs/cli.md."
)


EARLY_DEVICE = ("render",)
"""Commands whose device is opened on a thread while the rest imports (vk/early.py)."""


def _flag(argv: list[str], name: str, default: str) -> str:
    """The value the command line gives `name` (--name V or --name=V, the last one wins, as
    argparse takes it), read before the parser exists; a misreading only costs the early
    device (vk/early.take checks the parsed arguments)."""
    value = default
    for i, a in enumerate(argv):
        if a == name and i + 1 < len(argv):
            value = argv[i + 1]
        elif a.startswith(name + "="):
            value = a[len(name) + 1 :]
    return value


def _open_early(command: str | None, argv: list[str]) -> None:
    """A command that will open a device starts opening it now, under the imports."""
    if command not in EARLY_DEVICE or any(a in ("-h", "--help") for a in argv):
        return
    if _flag(argv, "--backend", "vulkan") != "vulkan":
        return
    from ..vk import early  # (the binding: ~20 ms, before numpy; the rest runs beside it)

    early.start(_flag(argv, "--device", "auto"), True if "--validate" in argv else None)


def _subparser(parser: ArgumentParser, command: str | None) -> ArgumentParser:
    """The parser of `command` (the top-level parser when there is none)."""
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction) and command in a.choices:
            return a.choices[command]
    return parser


def entry() -> NoReturn:
    """`vkparallax` and `python -m vkparallax`: main(), then the exit. After a command of
    EARLY_DEVICE (render: its files written and renamed, its device and the driver's shader
    cache closed by then) the process ends with os._exit once stdout and stderr are flushed
    and no other thread runs: the interpreter's teardown of the heap and the driver's static
    destructors were 0.05-0.09 s of a 0.9 s render on 2 cores (docs/performance.md §7)."""
    argv = sys.argv[1:]
    code = main(argv)
    command = argv[0] if argv and argv[0] in SUBCOMMANDS else None
    if command in EARLY_DEVICE and threading.active_count() == 1:
        early = sys.modules.get("vkparallax.vk.early")  # (loaded where it was started)
        if early is not None:
            early.close_untaken()
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        except (OSError, ValueError):  # (a closed pipe: the ordinary exit reports it)
            sys.exit(code)
        os._exit(code)
    sys.exit(code)


def main(argv: list[str] | None = None) -> int:
    """The command line `argv` (default sys.argv[1:]); returns the exit code (in-process:
    tests and tools call it; `entry` is the programs')."""
    argv = sys.argv[1:] if argv is None else argv
    debug = "--debug" in argv
    try:
        return _main(argv, debug)
    finally:
        status.configure()  # the level is this command's: a later call in-process starts afresh


def _main(argv: list[str], debug: bool) -> int:
    try:
        signals.install()  # in the try: a stop landing in it is a stop like any other
        # The imports under a stop signal held: a KeyboardInterrupt raised inside a C
        # extension's import comes out as its ImportError (numpy: "PyCapsule_Import could not
        # import module 'datetime'"), an internal error instead of "interrupted".
        if argv == ["--version"]:  # (argparse's answer, without building every command)
            print(f"vkparallax {__version__}")
            return 0
        with signals.held():
            command = argv[0] if argv and argv[0] in SUBCOMMANDS else None
            _open_early(command, argv)
            parser = build_parser(command) if command else build_parser()
        args, extras = parser.parse_known_args(argv)
        if extras:  # named by the subcommand's parser, which knows its flags' names
            _subparser(parser, getattr(args, "command", None)).unrecognized(extras)
        if not getattr(args, "_run", None):
            parser.print_help(sys.stderr)
            return 2
        status.configure(args.quiet, args.verbose)
        t0 = time.perf_counter()
        code = int(args._run(args) or 0)
        signals.check()  # a stop CPython could not raise where it landed: still a stop
        status.detail(f"{args.command}: exit {code} after {time.perf_counter() - t0:.3f} s")
        return code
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
            f"vkparallax: error: internal error: {type(e).__name__}: {_message(e)} (run "
            "with --debug for the traceback)",
            file=sys.stderr,
        )
        return 1


_OWN_PREFIX = re.compile(r"^vkparallax(?: [a-z]+)?: (?:error: )?")


def _message(e: Exception) -> str:
    """One line, without a prefix of ours it already carries (an argparse error names its
    parser: "vkparallax render: ..."), so every error reads "vkparallax: error: ..."."""
    return _OWN_PREFIX.sub("", " ".join(str(e).split()), count=1)

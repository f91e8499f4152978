"""A batch job's flags: a table of keys (TOML/JSON values, or CSV cells) becomes the argv of
`vkparallax render` -- or of `vkparallax animate` for an animate job -- which is parsed with
the very parser table that command uses (vkparallax.flags; vkparallax.animate.args). So a
job accepts exactly the flags its command does, with the same names, types, ranges and
one-line errors -- there is no second list of flags to drift.

`{"mode": 2, "eye": [0, 1, 2], "specular": false}` -> `--mode 2 --eye 0,1,2 --no-specular`.
A key may be spelt with '_' or '-' (and with a leading '--'); `flags` holds raw flags as one
string (`"--mode 2 --eye 0,1,2"`), read after the keys of the same table."""

from __future__ import annotations

import argparse
import functools
import shlex

from ..errors import UsageError
from ..flags import ArgumentParser, add_render_options, add_scene_arguments

COMMANDS = ("render", "animate", "preview")
"""The commands a job can be: a `[[job]]` renders, an `[[animate]]` table makes a clip, a
`[[preview]]` table makes `vkparallax preview` thumbnails (render's flags, minus the camera)."""
NOT_PER_JOB = {
    "device": "the device is set for the whole batch (vkparallax batch --device)",
    "validate": "validation is set for the whole batch (vkparallax batch --validate)",
    "output": "a job's output is a name inside the batch's -o folder",
    "debug": "--debug is a flag of vkparallax batch",
    "help": "not a render flag",
    "resume": "--resume is set for the whole batch (vkparallax batch --resume)",
    "quiet": "a batch job prints nothing (vkparallax batch --no-progress)",
}
"""Flags of `render`/`animate` that a job cannot set, and why (a clear error, not 'unknown')."""
_EXAMPLES = {
    "render": "a render flag such as material, mode, method, eye, size, max-samples",
    "animate": "an animate flag such as preset, keyframes, frames, duration, fps, caption, crf, "
    "or a scene flag such as material, mode, eye, size",
    "preview": "a scene flag such as material, mode, method, size, max-samples",
}

_TRUE = {"true", "yes", "on", "1"}
_FALSE = {"false", "no", "off", "0"}


class JobError(UsageError):
    """One job's keys or flags are bad: the job fails alone (its line in the summary)."""


@functools.cache
def job_parser(command: str = "render") -> argparse.ArgumentParser:
    """`render`'s flags minus output and device (the scene, material and render options), or
    `animate`'s minus output, device, --resume and --quiet."""
    p = ArgumentParser(prog=command, add_help=False, allow_abbrev=False)
    if command == "animate":
        from ..animate.args import add_job_arguments

        add_job_arguments(p)
    else:
        add_render_options(p)
        add_scene_arguments(p)
    return p


@functools.cache
def _actions(command: str = "render") -> dict[str, argparse.Action]:
    out = {}
    for a in job_parser(command)._actions:
        for s in a.option_strings:
            if s.startswith("--") and not s.startswith("--no-"):
                out[s[2:]] = a
    return out


def key_name(key: str) -> str:
    """A table key as a flag name: `max_samples`, `max-samples`, `--max-samples` ->
    `max-samples`."""
    return str(key).strip().lstrip("-").replace("_", "-")


def _number(v: object) -> str:
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _bool_of(key: str, v: object) -> bool:
    if isinstance(v, bool):
        return v
    if isinstance(v, str) and v.strip().lower() in _TRUE | _FALSE:
        return v.strip().lower() in _TRUE
    raise JobError(f"bad value {key} = {v!r}: expected true or false")


def value_argv(key: str, v: object, command: str = "render") -> list[str]:
    """One key = value as flags of `command` (JobError naming the key if it is not a flag or
    the value has the wrong shape; the flag's own type checks it further when parsed)."""
    name = key_name(key)
    if name in NOT_PER_JOB:
        raise JobError(f"bad key {key!r}: {NOT_PER_JOB[name]}")
    action = _actions(command).get(name)
    if action is None:
        if command == "animate" and name == "passes":
            raise JobError(
                f"bad key {key!r}: a clip's passes are written by `vkparallax animate --passes`"
                " (a batch clip's frames are joined without them)"
            )
        if command == "animate" and name in ("grid", "depth-out"):
            raise JobError(f"bad key {key!r}: --{name} is a render flag, not an animate one")
        raise JobError(
            f"unknown key {key!r}: expected {_EXAMPLES[command]} (see `vkparallax {command} "
            "--help`), output, name or flags"
        )
    flag = "--" + name
    if isinstance(action, argparse.BooleanOptionalAction):
        return [flag if _bool_of(key, v) else "--no-" + name]
    if action.nargs == 0:  # store_true: --grid, --invert-height
        return [flag] if _bool_of(key, v) else []
    if isinstance(v, bool):
        raise JobError(f"bad value {key} = {v!r}: expected a value for {flag}, not true/false")
    if isinstance(v, list | tuple):
        if not v or not all(isinstance(c, int | float) and not isinstance(c, bool) for c in v):
            raise JobError(f"bad value {key} = {v!r}: expected a list of numbers")
        sep = "x" if name == "size" else ","
        return [flag, sep.join(_number(c) for c in v)]
    if isinstance(v, int | float | str):
        return [flag, _number(v)]
    raise JobError(f"bad value {key} = {v!r}: expected a string, number or list of numbers")


def table_argv(
    table: dict, skip: frozenset[str] = frozenset(), command: str = "render"
) -> list[str]:
    """A table's keys (minus `skip`, and minus empty CSV cells) as flags of `command`, then
    its `flags` string."""
    argv: list[str] = []
    for key, v in table.items():
        if key in skip or key == "flags" or v is None or (isinstance(v, str) and v == ""):
            continue
        argv += value_argv(key, v, command)
    raw = table.get("flags")
    if raw not in (None, ""):
        if not isinstance(raw, str):
            raise JobError(f"bad value flags = {raw!r}: expected a string of {command} flags")
        try:
            argv += shlex.split(raw)
        except ValueError as e:
            raise JobError(f"bad value flags = {raw!r}: {e}") from None
    return argv


def parse(argv: list[str] | tuple[str, ...], command: str = "render") -> argparse.Namespace:
    """The job's flags parsed as `command` parses them (JobError: one line)."""
    try:
        args, extra = job_parser(command).parse_known_args(list(argv))
    except UsageError as e:
        raise JobError(str(e).removeprefix(f"{command}: ")) from None
    for tok in extra:
        name = key_name(tok.split("=", 1)[0]) if tok.startswith("-") else ""
        if name in NOT_PER_JOB or tok == "-o":
            raise JobError(f"bad flag {tok}: {NOT_PER_JOB.get(name, NOT_PER_JOB['output'])}")
    if extra:
        raise JobError(f"unrecognised flags: {' '.join(extra)} (see `vkparallax {command} --help`)")
    return args


def shared_flags(argv: list[str], command: str) -> list[str]:
    """The flags of `[defaults]` (render flags) that a job of `command` takes: an animate job
    gets every scene, material and --backend flag of the defaults, not render's own --grid
    and --depth-out."""
    if command == "render":
        return list(argv)
    theirs, mine = _actions("render"), _actions(command)
    out: list[str] = []
    it = iter(argv)
    for tok in it:
        name = tok[2:].split("=", 1)[0] if tok.startswith("--") else ""
        action = theirs.get(name)
        if action is not None and name not in mine:
            if action.nargs != 0 and "=" not in tok:
                next(it, None)  # its value
            continue
        out.append(tok)
    return out

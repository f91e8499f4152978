"""Keyframe files (TOML or JSON): any Scene field at given times, in between interpolated.

    interpolation = "smoothstep"   # default of every segment: linear | smoothstep
    sphere = ["eye"]               # vectors interpolated on a sphere (else per component)

    [[keyframes]]
    time = 0                       # seconds, strictly increasing
    eye = [0, 1.2, 2.2]
    mode = 0
    caption = "mode 0"             # shown from here until the next keyframe with a caption

    [[keyframes]]
    time = 2
    eye = [2.2, 1.2, 0]
    mode = 3
    interpolation = "linear"       # the segments that start at this keyframe

JSON is the same document: {"interpolation": ..., "keyframes": [{"time": 0, ...}, ...]}.

Each field has its own track, made of the keyframes that set it: before its first keyframe it
holds that value, after its last the last one. Numbers are interpolated; vectors (eye, target,
light, background) per component, or with `sphere` on a sphere: the eye about the target,
the light about the origin (distance and elevation linearly, azimuth the short way round, so
a full orbit takes four keyframes or more); integer, text and on/off fields (mode, samples,
method, specular) step: a value holds until the next keyframe sets another. Fields no keyframe
sets are the flags' (the clip's base scene). A clip's size is --size: width and height cannot
be keyed. Every value is checked by the Scene's own rule; an error is one line naming the file,
the keyframe (1 = the first) and the key. A file a keyframe names (`environment = "sky.hdr"`)
is read from the keyframe file's folder, never from the working directory, and checked to
exist when the file is read, before any frame is rendered."""

from __future__ import annotations

import difflib
import json
import math
import numbers
import sys
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError, SceneError, UsageError
from ..scene import DEFAULTS, FIELD_NAMES, Scene, file_field, files_from, names_file
from .timeline import Timeline, check_template, frame_count

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: the same parser, as the tomli package
    import tomli as tomllib

INTERPOLATIONS = ("linear", "smoothstep")
SPHERE_FIELDS = ("eye", "light")
TOP_KEYS = ("keyframes", "interpolation", "sphere")
KEYFRAME_KEYS = ("time", "caption", "interpolation")
KEYED_FIELDS = tuple(sorted(FIELD_NAMES - {"width", "height"}))
VECTORS = frozenset(n for n, d in DEFAULTS.items() if isinstance(d, tuple))
NUMBERS = frozenset(n for n, d in DEFAULTS.items() if isinstance(d, float) or d is None)
"""Interpolated fields (the rest -- int, text, bool -- step)."""


@dataclass(frozen=True)
class Keyframe:
    time: float
    values: dict = field(default_factory=dict)
    caption: str | None = None
    has_caption: bool = False
    interpolation: str = "linear"


@dataclass(frozen=True)
class Keyframes:
    """A parsed, validated keyframe document. `source` names it in messages."""

    keys: tuple[Keyframe, ...]
    sphere: frozenset = frozenset()
    source: str = "keyframes"

    def values_at(self, t: float, base: Scene | None = None) -> dict:
        """Every keyed field's value at time t (seconds). `base` gives the target an eye on
        a sphere turns about when no keyframe sets one (default the origin)."""
        out: dict[str, object] = {}
        for name in self._fields():
            track = [k for k in self.keys if name in k.values]
            out[name] = self._sample(name, track, t, base)
        return out

    def caption_at(self, t: float) -> str | None:
        """The caption of the last keyframe with one at or before t (None before any)."""
        cap = None
        for k in self.keys:
            if k.time > t + 1e-9:
                break
            if k.has_caption:
                cap = k.caption
        return cap

    @property
    def end(self) -> float:
        return self.keys[-1].time

    def _fields(self) -> list[str]:
        return sorted({n for k in self.keys for n in k.values})

    def _sample(self, name: str, track: list[Keyframe], t: float, base: Scene | None) -> object:
        if t <= track[0].time:
            return track[0].values[name]
        if t >= track[-1].time:
            return track[-1].values[name]
        i = max(j for j, k in enumerate(track) if k.time <= t)
        a, b = track[i], track[i + 1]
        va, vb = a.values[name], b.values[name]
        u = (t - a.time) / (b.time - a.time)
        if u == 0:
            return va
        if a.interpolation == "smoothstep":
            u = u * u * (3.0 - 2.0 * u)
        if name in VECTORS:
            if name in self.sphere:
                if name == "eye":
                    ends = tuple(self._target_at(x, base) for x in (a.time, b.time, t))
                else:
                    ends = ((0.0, 0.0, 0.0),) * 3
                return _slerp_orbit(va, vb, u, ends)
            return tuple(x + (y - x) * u for x, y in zip(va, vb, strict=True))
        if name in NUMBERS and va is not None and vb is not None:
            return va + (vb - va) * u
        return va  # stepped

    def _target_at(self, t: float, base: Scene | None) -> tuple:
        track = [k for k in self.keys if "target" in k.values]
        if track:
            return self._sample("target", track, t, base)  # type: ignore[return-value]
        return base.target if base is not None else (0.0, 0.0, 0.0)


def _orbit_of(v: tuple, c: tuple) -> tuple[float, float, float]:
    d = [x - y for x, y in zip(v, c, strict=True)]
    r = math.sqrt(sum(x * x for x in d))
    if r == 0:
        return 0.0, 0.0, 0.0
    return r, math.atan2(d[0], d[2]), math.asin(max(-1.0, min(1.0, d[1] / r)))


def _slerp_orbit(va: tuple, vb: tuple, u: float, centres: tuple) -> tuple:
    """Distance, elevation and azimuth (the short way) interpolated about a centre that may
    move: `centres` is the centre at either end and now (the eye's target, or the origin)."""
    ca, cb, cn = centres
    ra, ya, pa = _orbit_of(va, ca)
    rb, yb, pb = _orbit_of(vb, cb)
    if ra == 0 or rb == 0:
        return tuple(x + (y - x) * u for x, y in zip(va, vb, strict=True))
    dy = (yb - ya + math.pi) % (2 * math.pi) - math.pi
    r, yaw, pitch = ra + (rb - ra) * u, ya + dy * u, pa + (pb - pa) * u
    c = math.cos(pitch)
    return (
        cn[0] + r * c * math.sin(yaw),
        cn[1] + r * math.sin(pitch),
        cn[2] + r * c * math.cos(yaw),
    )


# -- reading and validation --------------------------------------------------------------------
def load(path: Path) -> Keyframes:
    """Read and validate a keyframe file (.toml or .json)."""
    path = Path(path)
    try:
        text = path.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read keyframes {path}: {e.strerror or e}") from None
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise UsageError(f"bad value --keyframes {path}: expected a .toml or .json file")
    try:
        if suffix == ".json":
            data = json.loads(text)
        else:
            data = tomllib.loads(text.decode("utf-8"))
    except (ValueError, UnicodeDecodeError) as e:
        kind = "JSON" if suffix == ".json" else "TOML"
        raise InputError(f"cannot read keyframes {path}: not valid {kind} ({e})") from None
    return parse(data, str(path), base=path.resolve().parent)


def _suggest(key: str, options: tuple[str, ...]) -> str:
    close = difflib.get_close_matches(key, options, n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _interpolation(value: object, where: str) -> str:
    if not isinstance(value, str) or value not in INTERPOLATIONS:
        raise UsageError(
            f"{where}: bad value interpolation {value!r}: expected one of "
            + ", ".join(INTERPOLATIONS)
        )
    return value


def parse(data: object, source: str = "keyframes", base: Path | None = None) -> Keyframes:
    """Validate a keyframe document (the dict a TOML/JSON file holds). `base`: the folder
    of the file it came from, from which its file names (an `environment`) are read, each
    checked to exist (None: a document from no file, its names used as given)."""
    if not isinstance(data, dict):
        raise UsageError(f"{source}: expected a table with a 'keyframes' list")
    for key in data:
        if key not in TOP_KEYS:
            raise UsageError(
                f"{source}: unknown key {key!r}{_suggest(key, TOP_KEYS + KEYED_FIELDS)}; "
                f"expected {', '.join(TOP_KEYS)} (scene fields go in [[keyframes]])"
            )
    default = _interpolation(data.get("interpolation", "linear"), source)
    sphere = data.get("sphere", [])
    if isinstance(sphere, str):
        sphere = [sphere]
    if not isinstance(sphere, list) or any(s not in SPHERE_FIELDS for s in sphere):
        raise UsageError(
            f"{source}: bad value sphere {data.get('sphere')!r}: expected a list of "
            + " and ".join(SPHERE_FIELDS)
        )
    raw = data.get("keyframes")
    if not isinstance(raw, list) or not raw:
        raise UsageError(f"{source}: no keyframes (expected [[keyframes]] tables, each a time)")
    keys: list[Keyframe] = []
    for i, kf in enumerate(raw, start=1):
        keys.append(_keyframe(kf, i, source, default, keys[-1] if keys else None, base))
    return Keyframes(tuple(keys), frozenset(sphere), source)


def _keyframe(
    kf: object, i: int, source: str, default: str, prev: Keyframe | None, base: Path | None
) -> Keyframe:
    where = f"{source}: keyframe {i}"
    if not isinstance(kf, dict):
        raise UsageError(f"{where}: expected a table of keys, got {kf!r}")
    if "time" not in kf:
        raise UsageError(f"{where}: missing key 'time' (seconds from the start)")
    t = kf["time"]
    real = isinstance(t, numbers.Real) and not isinstance(t, bool)  # (numpy scalars too)
    if not real or not math.isfinite(t) or t < 0:
        raise UsageError(f"{where}: bad value time {t!r}: expected seconds >= 0")
    where = f"{where} (time {t:g})"
    if prev is not None and t <= prev.time:
        raise UsageError(f"{where}: time must be after keyframe {i - 1}'s ({prev.time:g})")
    values: dict[str, object] = {}
    for key, v in kf.items():
        if key in KEYFRAME_KEYS:
            continue
        if key in ("width", "height", "size"):
            raise UsageError(f"{where}: key {key!r}: a clip has one size, set it with --size")
        if key not in FIELD_NAMES:
            raise UsageError(
                f"{where}: unknown key {key!r}{_suggest(key, KEYED_FIELDS + KEYFRAME_KEYS)}; "
                "expected a scene field (eye, mode, height_scale, ...), time, caption or "
                "interpolation"
            )
        try:
            got = file_field(key, v)
        except SceneError as e:
            raise UsageError(f"{where}: {e}") from None
        values.update(got)
        if key in got and base is not None and names_file(key, values[key]):
            values[key] = files_from(values, base)[key]
            if not Path(str(values[key])).is_file():
                raise UsageError(
                    f"{where}: bad value {key} {v!r}: no such file {values[key]} (a path in a "
                    f"keyframe file is read from the file's folder {base})"
                )
    caption = kf.get("caption")
    if caption is not None:
        if not isinstance(caption, str):
            raise UsageError(f"{where}: bad value caption {caption!r}: expected text")
        try:
            caption = check_template(caption, "caption") or None
        except UsageError as e:
            raise UsageError(f"{where}: {e}") from None
    interp = _interpolation(kf.get("interpolation", default), where)
    return Keyframe(float(t), values, caption, "caption" in kf, interp)


def timeline(
    kf: Keyframes,
    base: Scene,
    *,
    fps: float = 30.0,
    frames: int | None = None,
    duration: float | None = None,
) -> Timeline:
    """The clip: frame k is `base` with every keyed field at time k / fps. By default it runs
    to the last keyframe (included): floor(end * fps) + 1 frames."""
    if frames is None and duration is None:
        if kf.end <= 0:
            raise UsageError(
                f"{kf.source}: the keyframes end at time 0: give --duration or --frames"
            )
        n = frame_count(fps, frames=math.floor(kf.end * fps + 1e-9) + 1, default=0)
    else:
        n = frame_count(fps, frames=frames, duration=duration, default=0)
    scenes, caps = [], []
    for k in range(n):
        t = k / fps
        try:
            scenes.append(base.replace(**kf.values_at(t, base)))
        except SceneError as e:
            raise UsageError(f"{kf.source}: frame {k} (time {t:.3f} s): {e}") from None
        caps.append(kf.caption_at(t))
    return Timeline(tuple(scenes), fps, tuple(caps), "keyframes")

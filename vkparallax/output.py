"""Writing outputs, the one low module every command and library part writes files through:
atomically (temp file beside the target + rename, so a failed or interrupted run leaves
nothing half-written), all outputs of a command checked before any work and committed
together (`Outputs`), a symlinked output written to its target (as editors do), and OS
failures (no space, permission, a folder in the way) as one clear line.

An output that is a FIFO or a character device (`/dev/null`, `/dev/stdout`, a named pipe) is
a stream: the file is made in a private temp file and its bytes are then written into the
stream (never renamed over it, which would replace the device with a regular file). Any other
file that is not a regular one (a socket, a block device) is refused before any work
(spec §4.1). Names that come from data (a manifest's `name`, a jobs file's template fields)
become one safe file-name component through `safe_name`; names a user writes as paths are
checked by `check_name` (the same rule, as an error).

Also the writer of a rendered frame by its output name (`frame_writer`: the 8-bit image,
16-bit PNG through the display transform, or the linear radiance as OpenEXR), stdout as an
output (`-`), and the labelled 2x2 grid of the seed's figure 4. The image formats, their
encoders and the write(tmp) functions are imageio/'s (write.py, encode.py, exr.py, png.py)."""

from __future__ import annotations

import errno
import hashlib
import os
import shutil
import stat
import sys
import tempfile
import unicodedata
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from PIL import Image  # (ImageDraw, ImageFont: where a grid is labelled)

from . import signals
from .errors import UsageError, VkParallaxError
from .hits import Hits
from .imageio.encode import Encoding
from .imageio.exr import exr_writer
from .imageio.write import image_writer, is_hdr, needs_radiance, png16_writer

if TYPE_CHECKING:
    from PIL import ImageFont

    from .scene import Scene

MODE_LABELS = {
    0: "0: no bump, no parallax",
    1: "1: parallax only",
    2: "2: bump only",
    3: "3: bump + parallax",
}


def _os_reason(e: OSError) -> str:
    if e.errno == errno.ENOSPC:
        return "no space left on the device"
    if e.errno in (errno.EACCES, errno.EPERM):
        return "permission denied"
    if e.errno == errno.EISDIR:
        return "it is a folder"
    if e.errno == errno.EROFS:
        return "read-only file system"
    return e.strerror or str(e)


def target_of(path: Path) -> Path:
    """Where writing `path` lands: a symlink's (final) target, so that the link survives."""
    path = Path(path)
    if path.is_symlink():
        real = Path(os.path.realpath(path))
        if not os.path.lexists(real) and _stream_kind(path) is not None:
            return path  # /dev/stdout -> /proc/self/fd/1 -> "pipe:[N]": no name, a stream
        return real
    return path


def _stream_kind(real: Path) -> str | None:
    """'a FIFO' / 'a character device' for an existing stream, None for a regular or missing
    file; UsageError-worthy kinds come back from `_refused_kind`."""
    try:
        mode = os.stat(real).st_mode
    except OSError:
        return None
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode):
        return "a character device"
    return None


def _refused_kind(real: Path) -> str | None:
    """What an existing non-regular, non-stream, non-folder file is (None otherwise)."""
    try:
        mode = os.stat(real).st_mode
    except OSError:
        return None
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode) or stat.S_ISFIFO(mode) or stat.S_ISCHR(mode):
        return None
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISBLK(mode):
        return "a block device"
    return "not a regular file"


def check_writable(path: Path, flag: str = "--output") -> Path:
    """UsageError unless `path` can be written as a file: its folder exists and it is not a
    folder itself, nor a socket or block device (a FIFO or character device is written as a
    stream). Returns the path that will actually be written (a symlink's target)."""
    path = Path(path)
    real = target_of(path)
    parent = real.parent if str(real.parent) else Path(".")
    if real.is_dir():
        raise UsageError(f"bad value {flag} {path}: it is a folder, expected a file name")
    kind = _refused_kind(real)
    if kind is not None:
        raise UsageError(
            f"cannot write {flag} {path}: it is {kind}; expected a regular file, a FIFO or a "
            "character device"
        )
    stream = _stream_kind(real)
    if stream is not None:
        if not os.access(real, os.W_OK):
            raise UsageError(f"cannot write {flag} {path}: {stream} not writable")
        return real
    if not parent.is_dir():
        raise UsageError(f"cannot write {flag} {path}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"cannot write {flag} {path}: folder {parent} is not writable")
    return real


def file_arg(text: str) -> Path:
    """argparse type of a flag naming one output file: a name ending in `/` names a folder
    (`-o x.png/` used to write x.png, the slash lost by Path), so it is refused."""
    if text.endswith("/") and text != "-":
        import argparse

        raise argparse.ArgumentTypeError(
            f"{text!r} ends in /, which names a folder: expected a file name (drop the /)"
        )
    return Path(text)


NAME_BYTES = 200
"""The longest name (UTF-8 bytes) `safe_name` makes from data: room below the file system's
255 for an extension, a template's other fields and the temp file's `.NAME-XXXXXXXX`."""

PART_BYTES = 240
"""The longest component of an output path a user writes (`check_name`): 255 less the 10
bytes the temp file beside it adds (`.` and `-XXXXXXXX`) and a little."""


def safe_name(name: str) -> str:
    """One file-name component from a name that comes from data (a manifest's `name`, a
    template field): path separators and control characters become `_`, `.` and `..` become
    underscores, and a name over NAME_BYTES is cut with 8 hex digits of its hash (so two
    long names stay two files). Never a path, never empty."""
    out = "".join(
        "_" if c in "/\\" or unicodedata.category(c) == "Cc" else c for c in str(name)
    ).strip()
    if out in ("", ".", ".."):
        out = "_" * max(1, len(out))
    if len(out.encode()) > NAME_BYTES:
        tag = hashlib.sha256(str(name).encode("utf-8", "surrogatepass")).hexdigest()[:8]
        cut = out.encode()[: NAME_BYTES - 9].decode("utf-8", "ignore")
        out = f"{cut}-{tag}"
    return out


def check_name(part: str, where: str) -> str:
    """UsageError unless `part`, one component of an output path a user wrote, is a plain
    name: no control characters, at most PART_BYTES (`..` and absolute paths are the
    caller's rule: batch refuses them, a command's own -o may use them)."""
    bad = next((c for c in part if unicodedata.category(c) == "Cc"), None)
    if bad is not None:
        raise UsageError(f"bad name {part!r} in {where}: control character {bad!r} in a file name")
    if len(part.encode("utf-8", "surrogatepass")) > PART_BYTES:
        raise UsageError(
            f"bad name {part[:40]!r}... in {where}: {len(part.encode('utf-8', 'surrogatepass'))}"
            f" bytes, expected a file name of at most {PART_BYTES}"
        )
    return part


def _temp_beside(real: Path) -> Path:
    parent = real.parent if str(real.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{real.stem}-", suffix=real.suffix, dir=parent)
    except OSError as e:
        raise VkParallaxError(f"cannot write {real}: {_os_reason(e)}") from None
    os.close(fd)
    return Path(tmp)


def _temp_for(real: Path, shown: Path) -> Path:
    """The temp file an output is made in: beside it (renamed onto it), or for a stream in
    the system's temp folder (copied into it), named *suffix of the name given."""
    if _stream_kind(real) is None:
        return _temp_beside(real)
    try:
        fd, tmp = tempfile.mkstemp(prefix="vkparallax-", suffix=Path(shown).suffix)
    except OSError as e:
        raise VkParallaxError(f"cannot write {shown}: temp folder: {_os_reason(e)}") from None
    os.close(fd)
    return Path(tmp)


def _publish(tmp: Path, real: Path, shown: Path) -> None:
    if _stream_kind(real) is not None:
        _stream_into(tmp, real, shown)
        return
    umask = os.umask(0)
    os.umask(umask)
    try:
        st = os.lstat(real)
    except FileNotFoundError:
        st = None
    if st is not None and not (stat.S_ISREG(st.st_mode) or stat.S_ISLNK(st.st_mode)):
        raise VkParallaxError(f"cannot write {shown}: it is no longer a regular file")
    try:
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; outputs get the usual mode
        os.replace(tmp, real)
    except OSError as e:
        raise VkParallaxError(f"cannot write {shown}: {_os_reason(e)}") from None


def _stream_into(tmp: Path, real: Path, shown: Path) -> None:
    """Copy a finished temp file into a FIFO or character device (opened without O_CREAT or
    O_TRUNC: a stream is written, never made or replaced), then remove the temp file. A FIFO
    waits here for its reader (a stop signal still ends the wait)."""

    try:
        try:
            fd = os.open(real, os.O_WRONLY | os.O_NOCTTY)
        except OSError as e:
            raise VkParallaxError(f"cannot write {shown}: {_os_reason(e)}") from None
        with open(fd, "wb") as dst, open(tmp, "rb") as src:
            try:
                shutil.copyfileobj(src, dst)
                dst.flush()
            except BrokenPipeError:
                raise VkParallaxError(
                    f"cannot write {shown}: its reader closed it before the end"
                ) from None
            except OSError as e:
                raise VkParallaxError(f"cannot write {shown}: {_os_reason(e)}") from None
    finally:
        tmp.unlink(missing_ok=True)


def _library_oserror(e: RuntimeError) -> OSError | None:
    """The OSError behind a library's RuntimeError, where its message ends with the C
    library's text of one (OpenEXR reports "... No space left on device." so)."""
    text = str(e).rstrip(". ")
    for code in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.EACCES, errno.EROFS):
        if text.endswith(os.strerror(code)):
            return OSError(code, os.strerror(code))
    return None


def _write_temp(tmp: Path, write: Callable[[Path], object], shown: Path) -> None:
    try:
        write(tmp)
    except OSError as e:
        raise VkParallaxError(f"cannot write {shown}: {_os_reason(e)}") from None
    except RuntimeError as e:
        oe = _library_oserror(e)
        if oe is None:
            raise
        raise VkParallaxError(f"cannot write {shown}: {_os_reason(oe)}") from None


def atomic_write(path: Path, write: Callable[[Path], object]) -> None:
    """Call write(tmp_path) then rename onto `path` (a symlink's target): nothing
    half-written is left behind, whatever stops the write (an error, Ctrl-C, SIGTERM). A FIFO
    or character device gets the finished bytes written into it instead."""
    path = Path(path)
    real = check_writable(path, "output")
    tmp = None
    try:
        with signals.held():
            tmp = _temp_for(real, path)
        _write_temp(tmp, write, path)
        _publish(tmp, real, path)
    except BaseException:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
        raise


@contextmanager
def made_folder(path: Path, flag: str = "--output") -> Iterator[Path]:
    """Make the folder a command writes its outputs into (and its missing parents); when the
    command fails or is stopped, the folders this made are removed again where empty (a
    stopped command leaves no empty folder behind)."""
    path = Path(path)
    made: list[Path] = []
    p = path
    while not os.path.lexists(p) and p != p.parent:
        made.append(p)  # deepest first
        p = p.parent
    try:  # (a signal held during the mkdir is raised as `held` ends: inside this try, so the
        # folders just made are removed for it too -- it once escaped between the two)
        try:
            with signals.held():
                path.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            reason = "a file is in the way" if isinstance(e, FileExistsError) else _os_reason(e)
            raise UsageError(f"cannot make folder {flag} {path}: {reason}") from None
        yield path
    except BaseException:
        for d in made:
            try:
                d.rmdir()
            except OSError:
                break  # not empty (or gone): neither are those above it
        raise


class Outputs:
    """Every file one command writes, checked before any work (`add`), written to temp files
    as the work produces them (`write`) and renamed into place together (`commit`) -- or all
    removed if the command fails or is stopped (use as a context manager)."""

    def __init__(self) -> None:
        self._planned: dict[Path, tuple[str, Path]] = {}  # real path -> (flag, shown path)
        self._temps: dict[Path, Path] = {}  # real path -> temp file

    def add(self, path: Path | None, flag: str) -> Path | None:
        """Plan an output (None: not asked for). UsageError when it cannot be written or is
        the same file as another output of the command."""
        if path is None:
            return None
        path = Path(path)
        real = check_writable(path, flag)
        key = Path(os.path.abspath(real))
        if key in self._planned:
            other = self._planned[key][0]
            raise UsageError(f"bad value {flag} {path}: the same file as {other}")
        self._planned[key] = (flag, path)
        return path

    def write(self, path: Path, write: Callable[[Path], object]) -> None:
        """Write a planned output into its temp file (renamed by `commit`)."""
        key = Path(os.path.abspath(target_of(Path(path))))
        if key not in self._planned:
            raise ValueError(f"Outputs.write: {path} was not planned with add()")
        with signals.held():
            tmp = self._temps.get(key) or _temp_for(key, self._planned[key][1])
            self._temps[key] = tmp
        _write_temp(tmp, write, self._planned[key][1])

    def commit(self) -> None:
        """Rename every written temp file onto its target (signals held meanwhile, so that
        a command's outputs appear together). Streams (FIFOs, devices) are written first,
        with signals free: a FIFO waits for its reader, and a stop must still end that."""
        for key, tmp in list(self._temps.items()):
            if _stream_kind(key) is not None:
                _publish(tmp, key, self._planned[key][1])
                del self._temps[key]
        with signals.held():
            for key, tmp in list(self._temps.items()):
                _publish(tmp, key, self._planned[key][1])
                del self._temps[key]

    def abort(self) -> None:
        """Remove every temp file (nothing of this command is left)."""
        for tmp in self._temps.values():
            tmp.unlink(missing_ok=True)
        self._temps.clear()

    def __enter__(self) -> Outputs:
        return self

    def __exit__(self, exc_type: object, *rest: object) -> None:
        if exc_type is None:
            try:
                self.commit()
            except BaseException:
                self.abort()
                raise
        else:
            self.abort()


STDOUT = Path("-")
"""The output name `-`: the image goes to stdout (as PNG), nothing else does."""


def is_stdout(path: Path | str | None) -> bool:
    """True for the output name `-` (write to stdout)."""
    return path is not None and str(path) == "-"


def check_stdout(flag: str = "--output") -> None:
    """UsageError for `FLAG -` when stdout is a terminal (binary there helps nobody)."""

    if sys.stdout.isatty():
        raise UsageError(
            f"bad value {flag} -: stdout is a terminal; redirect it (> out.png, | display) or "
            "give a file name"
        )


def display16(radiance: np.ndarray, scene: Scene) -> np.ndarray:
    """(H, W, 4) uint16 of a render's radiance: pbr through its display transform (spec
    §7), lab's colour clamped (spec §2), alpha the radiance's (65535 on the surface; 0 off
    it only with `--background none`)."""
    from .tonemap import quantise

    c = radiance[..., :3]
    shown = scene.shading_model.display(c, scene)
    out = np.full(radiance.shape[:2] + (4,), 65535, np.uint16)
    out[..., :3] = quantise(shown, 16)
    out[..., 3] = np.where(radiance[..., 3] > 0, 65535, 0)
    return out


def frame_writer(
    result: np.ndarray | Hits,
    scene: Scene,
    path: Path,
    *,
    bit_depth: int = 8,
    exr_type: str = "half",
    encoding: Encoding | None = None,
    layers: dict[str, np.ndarray] | None = None,
) -> Callable[[Path], None]:
    """The write(tmp) of one rendered frame to `path` by its extension: .exr the linear
    radiance (with the channels `layers`, the render passes: passes.exr_channels), 16-bit PNG
    the display transform at 16 bits, else the 8-bit image. `result` is an (H, W, 4) uint8
    image or Hits (with radiance where `needs_radiance`)."""
    if needs_radiance(path, bit_depth):
        radiance = result.radiance if isinstance(result, Hits) else None
        if radiance is None:
            raise ValueError(f"frame_writer: {path} needs the render's radiance")
        if is_hdr(path):
            return exr_writer(radiance, exr_type, layers)
        return png16_writer(display16(radiance, scene), encoding)
    image = result.image if isinstance(result, Hits) else result
    return image_writer(image, path, encoding)


def write_stdout(write: Callable[[Path], object], suffix: str = ".png") -> None:
    """Run write(tmp) into a temporary file named *suffix and copy its bytes to stdout (for
    `-o -`): the same bytes the file output would hold, nothing on stdout if the write fails."""

    with tempfile.TemporaryDirectory(prefix="vkparallax-") as d:
        tmp = Path(d) / f"out{suffix}"
        _write_temp(tmp, write, STDOUT)
        try:
            sys.stdout.flush()
            with open(tmp, "rb") as f:
                shutil.copyfileobj(f, sys.stdout.buffer)
            sys.stdout.buffer.flush()
        except BrokenPipeError:
            raise  # the reader left: the CLI stops quietly (exit 141), as Unix tools do
        except OSError as e:
            try:  # what is left in stdout's buffer must not fail again at exit
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            except OSError:
                pass
            raise VkParallaxError(f"cannot write to stdout: {_os_reason(e)}") from None


def save_image(rgba: np.ndarray, path: Path) -> None:
    """Save (H, W, 4) uint8 to `path` (format from the extension), atomically."""
    atomic_write(Path(path), image_writer(rgba, path))


def _font(h: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=max(12, h // 24))
    except TypeError:  # Pillow < 10.1
        return ImageFont.load_default()


def _labelled(
    im: np.ndarray, text: str, font: ImageFont.FreeTypeFont | ImageFont.ImageFont
) -> Image.Image:
    """One tile with `text` in white on a black box at its top left."""
    h = im.shape[0]
    from PIL import ImageDraw

    tile = Image.fromarray(im, "RGBA")
    d = ImageDraw.Draw(tile)
    pad = max(4, h // 60)
    box = d.textbbox((pad, pad), text, font=font)
    d.rectangle(
        (box[0] - pad // 2, box[1] - pad // 2, box[2] + pad // 2, box[3] + pad // 2),
        fill=(0, 0, 0, 255),
    )
    d.text((pad, pad), text, fill=(255, 255, 255, 255), font=font)
    return tile


def grid(images: dict[int, np.ndarray], labels: dict[int, str] | None = None) -> np.ndarray:
    """Four (H, W, 4) images in a labelled 2x2 grid (mode 0 top left, 3 bottom right)."""
    labels = labels or MODE_LABELS
    h, w = images[0].shape[:2]
    out = Image.new("RGBA", (2 * w, 2 * h))
    font = _font(h)
    for k, im in images.items():
        out.paste(_labelled(im, labels[k], font), ((k % 2) * w, (k // 2) * h))
    return np.asarray(out)


def row(images: list[np.ndarray], labels: list[str]) -> np.ndarray:
    """(H, W, 4) images side by side, each labelled as the --grid cells are."""
    h, w = images[0].shape[:2]
    out = Image.new("RGBA", (len(images) * w, h))
    font = _font(h)
    for k, (im, text) in enumerate(zip(images, labels, strict=True)):
        out.paste(_labelled(im, text, font), (k * w, 0))
    return np.asarray(out)

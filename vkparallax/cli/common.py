"""Flags shared by every subcommand that draws a scene (render, view, bench, compare):
one definition, so names and defaults cannot drift between them (SPEC §1-4)."""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from pathlib import Path

from ..errors import UsageError, VkParallaxError
from ..scene import METHODS, SAMPLES_FROM, SHADING_NORMALS, SHADOWS, SPECULAR_MODELS, Scene
from ..textures.sets import USER_HEIGHT_SCALE

D = Scene()


def finite_float(text: str) -> float:
    """argparse type: a finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def vec3(text: str) -> tuple[float, float, float]:
    """argparse type: X,Y,Z (three finite numbers)."""
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Y,Z (three comma-separated numbers)")
    return tuple(finite_float(p) for p in parts)  # type: ignore[return-value]


def color3(text: str) -> tuple[float, float, float]:
    """argparse type: R,G,B in 0..1, or 0..255 when any component is above 1, or #RRGGBB."""
    t = text.strip()
    if t.startswith("#") and len(t) == 7:
        try:
            return tuple(int(t[i : i + 2], 16) / 255 for i in (1, 3, 5))  # type: ignore[return-value]
        except ValueError:
            pass
        raise argparse.ArgumentTypeError(f"{text!r} is not #RRGGBB")
    v = vec3(t)
    scale = 255.0 if max(v) > 1 else 1.0
    if min(v) < 0 or max(v) > 255:
        raise argparse.ArgumentTypeError(f"{text!r}: components must be in 0..1 or 0..255")
    return tuple(c / scale for c in v)  # type: ignore[return-value]


def size(text: str) -> tuple[int, int]:
    """argparse type: WxH, both positive integers."""
    try:
        w, h = (int(p) for p in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not WxH (e.g. 800x600)") from None
    if w <= 0 or h <= 0:
        raise argparse.ArgumentTypeError(f"{text!r}: width and height must be positive")
    return w, h


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return v


def _csv(v: tuple) -> str:
    """A default as the user would type it (argparse applies `type` to string defaults)."""
    return ",".join(f"{c:g}" for c in v)


def add_scene_arguments(p: argparse.ArgumentParser) -> None:
    """The scene flags of SPEC §1-3 plus material and device selection."""
    g = p.add_argument_group("scene (SPEC §1)")
    g.add_argument(
        "--size",
        type=size,
        default=f"{D.width}x{D.height}",
        metavar="WxH",
        help="image size in pixels",
    )
    g.add_argument("--eye", type=vec3, default=_csv(D.eye), metavar="X,Y,Z", help="camera position")
    g.add_argument(
        "--target",
        type=vec3,
        default=_csv(D.target),
        metavar="X,Y,Z",
        help="point the camera looks at",
    )
    g.add_argument(
        "--fov",
        type=finite_float,
        default=D.fov,
        metavar="DEG",
        help="vertical field of view in degrees",
    )
    g.add_argument(
        "--light",
        type=vec3,
        default=_csv(D.light),
        metavar="X,Y,Z",
        help="world direction from the surface toward the light",
    )
    g.add_argument(
        "--background",
        type=color3,
        default=_csv(D.background),
        metavar="R,G,B",
        help="colour of pixels that miss the quad (0..1, 0..255 or #RRGGBB)",
    )
    g = p.add_argument_group("material and textures")
    g.add_argument(
        "--material",
        default=None,
        metavar="NAME|PATH",
        help="built-in material name or a material folder/manifest (default: the first built-in)",
    )
    g.add_argument("--color", type=Path, default=None, metavar="FILE", help="colour map file")
    g.add_argument(
        "--normal",
        type=Path,
        default=None,
        metavar="FILE",
        help="normal map file (its alpha is the height unless --height is given)",
    )
    g.add_argument(
        "--height",
        type=Path,
        default=None,
        metavar="FILE",
        help="height map file (alone: the normal map is derived from it)",
    )
    g.add_argument(
        "--normal-convention",
        choices=("directx", "opengl"),
        default="directx",
        help="normal map green axis: directx (G along +v) or opengl (flipped)",
    )
    g.add_argument(
        "--invert-height", action="store_true", help="the height input is a depth map (1 = deepest)"
    )
    g.add_argument(
        "--height-scale",
        type=finite_float,
        default=None,
        metavar="F",
        help="depth of height 0 below the polygon, in UV units "
        "(default: the material's, 0.05 for user files)",
    )
    g.add_argument(
        "--tiling",
        type=finite_float,
        default=D.tiling,
        metavar="F",
        help="texture repeats across the quad",
    )
    g = p.add_argument_group("modes and shading (SPEC §2)")
    g.add_argument(
        "--mode",
        type=int,
        choices=(0, 1, 2, 3),
        default=D.mode,
        help="0 flat, 1 parallax only, 2 bump only, 3 bump + parallax",
    )
    g.add_argument(
        "--shading-normal",
        choices=SHADING_NORMALS,
        default=D.shading_normal,
        help="shade with the bumped normal or the surface normal (0,0,1)",
    )
    g.add_argument(
        "--no-specular", dest="specular", action="store_false", help="turn the specular term off"
    )
    g.add_argument(
        "--specular-model",
        choices=SPECULAR_MODELS,
        default=D.specular_model,
        help="Blinn-Phong (N.H) or Phong (R.E)",
    )
    g.add_argument(
        "--specular-strength",
        type=finite_float,
        default=D.specular_strength,
        metavar="KS",
        help="specular weight ks",
    )
    g.add_argument(
        "--shininess", type=finite_float, default=D.shininess, metavar="P", help="specular exponent"
    )
    g.add_argument(
        "--ambient", type=finite_float, default=D.ambient, metavar="W", help="ambient weight"
    )
    g.add_argument(
        "--diffuse", type=finite_float, default=D.diffuse, metavar="W", help="diffuse weight"
    )
    g = p.add_argument_group("marching (SPEC §3)")
    g.add_argument(
        "--method",
        choices=METHODS,
        default=D.method,
        help="marching method (docs/methods.md): pom (SPEC's default), offset (one tap, "
        "offset limiting), steep (layers, no refinement), relief (layers + binary "
        "refinement), secant (layers + secant refinement), cone (cone stepping, never skips a "
        "hit), exact (max-mip traversal: the exact hit of SPEC §1)",
    )
    g.add_argument(
        "--min-samples",
        type=positive_int,
        default=D.min_samples,
        metavar="N",
        help="samples when looking straight down",
    )
    g.add_argument(
        "--max-samples",
        type=positive_int,
        default=D.max_samples,
        metavar="N",
        help="samples at grazing angles",
    )
    g.add_argument(
        "--step-size",
        type=finite_float,
        default=None,
        metavar="S",
        help="fixed step (n = ceil(1/S)) instead of the view-angle sample count",
    )
    g.add_argument(
        "--refine-steps",
        type=int,
        default=D.refine_steps,
        metavar="N",
        help="relief: binary refinement steps; secant: at most N secant steps (early exit)",
    )
    g.add_argument(
        "--samples-from",
        choices=SAMPLES_FROM,
        default=D.samples_from,
        help="sample count from the view angle (SPEC §3) or from the screen-space footprint "
        "(one sample per pixel the ray's path covers, within --min/--max-samples)",
    )
    g.add_argument(
        "--lod-threshold",
        type=finite_float,
        default=D.lod_threshold,
        metavar="L",
        help="height-map mip level past which parallax fades to bump mapping (over the last "
        "level before it, as in Tatarchuk's POM)",
    )
    g.add_argument(
        "--silhouette",
        action="store_true",
        help="rays that leave the quad's texture before their hit show the background "
        "(for materials that do not tile: the quad's edge shows the relief's profile)",
    )
    g = p.add_argument_group("self-shadowing")
    g.add_argument(
        "--shadows",
        choices=SHADOWS,
        default=D.shadows,
        help="march from the hit toward the light: hard (binary) or soft (Tatarchuk's "
        "penumbra); shadows darken diffuse and specular only",
    )
    g.add_argument(
        "--shadow-softening",
        type=finite_float,
        default=D.shadow_softening,
        metavar="F",
        help="soft shadows: how fast an occluder darkens (larger is harder)",
    )


def add_device_arguments(p: argparse.ArgumentParser) -> None:
    """--device and --validate, for subcommands that open a Vulkan device."""
    p.add_argument(
        "--device",
        default="auto",
        metavar="auto|cpu|gpu|INDEX",
        help="Vulkan device: auto prefers discrete > integrated > CPU",
    )
    p.add_argument(
        "--validate",
        action="store_true",
        default=os.environ.get("VKPARALLAX_VALIDATE", "") not in ("", "0"),
        help="enable the Khronos validation layer (also VKPARALLAX_VALIDATE=1)",
    )


def scene_from_args(args: argparse.Namespace, material_defaults: dict | None = None) -> Scene:
    """A validated Scene from parsed flags. Material defaults fill flags left at default."""
    fields = {
        "width": args.size[0],
        "height": args.size[1],
        "eye": args.eye,
        "target": args.target,
        "fov": args.fov,
        "light": args.light,
        "background": args.background,
        "mode": args.mode,
        "method": args.method,
        "min_samples": args.min_samples,
        "max_samples": args.max_samples,
        "step_size": args.step_size,
        "height_scale": args.height_scale,
        "tiling": args.tiling,
        "specular": args.specular,
        "specular_model": args.specular_model,
        "specular_strength": args.specular_strength,
        "shininess": args.shininess,
        "ambient": args.ambient,
        "diffuse": args.diffuse,
        "shading_normal": args.shading_normal,
        "refine_steps": args.refine_steps,
        "samples_from": args.samples_from,
        "lod_threshold": args.lod_threshold,
        "silhouette": args.silhouette,
        "shadows": args.shadows,
        "shadow_softening": args.shadow_softening,
    }
    for k, v in (material_defaults or {}).items():
        if k in fields and fields[k] == getattr(D, k):
            fields[k] = v
    return Scene(**fields).validated()


def material_from_args(args: argparse.Namespace) -> object:
    """The Material named by --material or by --color/--normal/--height."""
    from .. import textures

    files = [args.color, args.normal, args.height]
    if any(f is not None for f in files):
        if args.material is not None:
            raise UsageError("give either --material or --color/--normal/--height, not both")
        # The height scale also shapes a normal map derived from --height alone.
        hs = args.height_scale if args.height_scale is not None else USER_HEIGHT_SCALE
        if not (math.isfinite(hs) and 0 <= hs <= 10):
            raise UsageError(f"bad value --height-scale {hs}: expected a number between 0 and 10")
        return textures.material_from_files(
            color=args.color,
            normal=args.normal,
            height=args.height,
            normal_convention=args.normal_convention,
            invert_height=args.invert_height,
            height_scale=hs,
        )
    name = args.material or textures.builtin_names()[0]
    return textures.load_material(name)


def atomic_write(path: Path, write: object) -> None:
    """Call write(tmp_path) then rename onto `path`: nothing half-written is left behind."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"cannot write {path}: folder {parent} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=path.suffix, dir=parent)
    except OSError as e:
        raise VkParallaxError(f"cannot write {path}: {e.strerror}") from None
    os.close(fd)
    try:
        write(Path(tmp))  # type: ignore[operator]
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; outputs get the usual mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise

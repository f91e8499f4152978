"""A material: the colour, normal and height maps a render samples, plus its defaults.

The arrays here are the *source of truth* for both renderers: `texture_levels()` gives the
exact texels (and mip levels) that the Vulkan path uploads and the numpy reference samples.

The normal and height maps are either arrays (the built-in sets) or row-band maps
(`maps.RowMap`: a file material keeps the decoded file and computes the floats a band at a
time). `texture_levels()` streams either through `mips.texel_levels`, so level 0 never
exists as a float image and the texels are the same bits either way.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from ..errors import SceneError
from ..scene import MAX_SIZE, check_field
from ..shading_model import MODELS
from .bake import encode_normals
from .maps import RowMap, array_map
from .mips import level_sizes, quantise_rows, texel_levels


@dataclass
class TextureData:
    """One texture as uploaded: Vulkan format name and its mip levels (level 0 first).

    Each level is (h, w, channels) of the storage dtype (uint8 or uint16, UNORM)."""

    format: str
    levels: list[np.ndarray]

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of level 0."""
        return self.levels[0].shape[1], self.levels[0].shape[0]

    @property
    def nbytes(self) -> int:
        return sum(lv.nbytes for lv in self.levels)

    def as_float(self, level: int) -> np.ndarray:
        """Level `level` as the shader sees it: float32 in [0, 1] (UNORM decode)."""
        a = self.levels[level]
        if a.dtype.kind == "f":  # a float texture (the flat normal's stand-in)
            return a.astype(np.float32)
        return a.astype(np.float32) / float(np.iinfo(a.dtype).max)


FLAT_NORMAL = TextureData("R16G16B16A16_SFLOAT", [np.array([[[0.5, 0.5, 1.0, 1.0]]], np.float16)])
"""The normal texture of a material without a normal map (nor a height to derive one
from): (0, 0, 1) exactly. An 8-bit texel cannot say 0 (128/255 decodes to +0.0039, a
0.3 degree tilt: directional light about 1 % bright at 60 degrees); half floats say 0.5
exactly, and n = 2t - 1 gives 0 (the numpy reference, the OpenGL peer). The Vulkan
renderer does not sample it at all (`Material.flat_normal`: its F_BUMP variant off)."""


def _is_flat(n: object) -> bool:
    """Whether a normal map is the one-texel flat stand-in (0, 0, 1) (sets.py makes it)."""
    return (
        isinstance(n, np.ndarray)
        and n.shape == (1, 1, 3)
        and bool(np.all(n[0, 0] == np.array([0.0, 0.0, 1.0], n.dtype)))
    )


ORM_MAPS = ("occlusion", "roughness", "metallic")
"""The channels of a material's packed ORM map, in order (R, G, B)."""


def _rows_of(m: np.ndarray | RowMap) -> RowMap:
    return m if isinstance(m, RowMap) else array_map(m)


_U8 = np.arange(256, dtype=np.uint8)
_U8_EXACT = bool(np.array_equal(quantise_rows(_U8.astype(np.float32) / 255.0, np.uint8), _U8))
"""True when uint8 -> float32 / 255 -> texel gives the uint8 back (it does, for every value,
with IEEE float32): the colour map is then its own level 0, not a copy."""


class Material:
    """Colour + tangent-space normal (DirectX convention, spec §1) + height (1 = top).

    color:  (H, W, 4) uint8 RGBA, or uint16 (a 16-bit colour map, kept at 16 bits on the
            GPU), no gamma.
    normal: (H, W, 3) float32 unit vectors, x along +u, y along +v (image down), z = N.
    height: (H, W) float32 in [0, 1]; `height_bits` (8 or 16) is the precision kept on the GPU.
    Maps may have different sizes. `normal` and `height` may be given as RowMaps (3 and 1
    channels); reading the attribute then computes the whole float array on each access
    (12 / 4 bytes a texel), which renderers never do: they use `texture_levels()`.
    The arrays are frozen when given (`frozen`: read-only, a view copied first), so a render
    never shows a stale upload; assign a new map instead of writing into one.
    """

    pbr_default = False
    """True for a file material that brings PBR maps: with --environment given, its render
    defaults to --shading pbr --tonemap neutral (scene.material_defaults; spec §7.1)."""

    def __init__(
        self,
        name: str,
        color: np.ndarray,
        normal: np.ndarray | RowMap,
        height: np.ndarray | RowMap,
        height_scale: float = 0.05,
        height_bits: int = 8,
        description: str = "",
        defaults: dict | None = None,
        orm: np.ndarray | Callable[[], np.ndarray] | None = None,
        orm_maps: tuple[str, ...] = (),
        tiles: bool = True,
    ) -> None:
        self.name = name
        # --shading pbr (spec §7): packed (H, W, 3) occlusion, roughness, metallic (uint8 or
        # uint16 UNORM, or float in 0..1) and which of them the material really has (a
        # missing one is 1 in the map; the scene's constant applies: docs/pbr.md)
        # `orm` may be a callable giving the array: a file material's maps are then decoded
        # only when a render first asks for them (--shading pbr; textures/library.py)
        self._orm_load = orm if callable(orm) else None
        self._orm = None if callable(orm) else frozen(orm)
        self.orm_maps = tuple(orm_maps)
        self._orm_levels: TextureData | None = None
        self._color = frozen(color)
        self._normal = frozen(normal)
        self._height = frozen(height)
        self.height_scale = height_scale
        self.height_bits = height_bits
        self.description = description
        self.defaults = {} if defaults is None else defaults  # scene field -> default
        # Whether the maps repeat seamlessly: False (user photos, a manifest's tiles = false)
        # makes --silhouette the material's default (scene.resolve), so that the quad's edge
        # does not show the opposite edge wrapped round.
        self.tiles = bool(tiles)
        self._levels: dict[str, TextureData] | None = None
        self._validate()

    def _validate(self) -> None:
        """SceneError (one line) for what the API would otherwise hand the GPU: the checks
        the command line's loaders make, for Materials built by hand."""

        def bad(what: str) -> SceneError:
            return SceneError(f"bad material {self.name!r}: {what}")

        if not isinstance(self.name, str):
            raise SceneError(f"bad material name {self.name!r}: expected a string")
        for key, m in (("color", self._color), ("normal", self._normal), ("height", self._height)):
            self._check_map(key, m)
        if self.height_bits not in (8, 16):
            raise bad(f"height_bits {self.height_bits!r}: expected 8 or 16")
        check_field("height_scale", self.height_scale)
        self._check_orm(self._orm)
        bad_maps = set(self.orm_maps) - set(ORM_MAPS)
        if bad_maps or (self.orm_maps and self._orm is None and self._orm_load is None):
            raise bad(f"orm_maps {self.orm_maps}: expected some of {ORM_MAPS} with an orm map")
        for k, v in self.defaults.items():
            if k in ("width", "height"):
                raise bad(f"default {k}: the image size is not a material default")
            check_field(k, v)

    def _bad(self, what: str) -> Exception:
        return SceneError(f"bad material {self.name!r}: {what}")

    def _check_map(self, key: str, m: object) -> None:
        """SceneError for a colour / normal / height map the renderers cannot take (at
        construction and when a map is replaced: `m.height = ...`)."""

        if key == "color":
            c = m
            if not (
                isinstance(c, np.ndarray)
                and c.dtype in (np.uint8, np.uint16)
                and c.ndim == 3
                and c.shape[2] == 4
            ):
                got = f"{getattr(c, 'shape', type(c).__name__)} {getattr(c, 'dtype', '')}"
                raise self._bad(
                    f"color is {got.strip()}: expected an (H, W, 4) uint8 or uint16 array"
                )
            w, h = c.shape[1], c.shape[0]
        else:
            channels = 3 if key == "normal" else 1
            if isinstance(m, RowMap):
                ok = m.channels == channels
            else:
                ok = (
                    isinstance(m, np.ndarray)
                    and np.issubdtype(m.dtype, np.floating)
                    and (m.ndim == 3 and m.shape[2] == 3 if channels == 3 else m.ndim == 2)
                )
            if not ok:
                shape = "(H, W, 3)" if channels == 3 else "(H, W)"
                raise self._bad(f"{key} map: expected a float {shape} array (or a RowMap)")
            assert isinstance(m, np.ndarray | RowMap)  # (ok says so)
            r = _rows_of(m)
            w, h = r.width, r.height
        if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
            raise self._bad(f"{key} map is {w}x{h}: expected 1..{MAX_SIZE} texels a side")
        if isinstance(m, np.ndarray) and key in ("normal", "height") and m.size:
            with np.errstate(invalid="ignore"):
                lo, hi = float(np.min(m)), float(np.max(m))
            if key == "height" and not (0.0 <= lo and hi <= 1.0):  # (NaN too)
                raise self._bad(f"height values {lo:g}..{hi:g}: expected 0..1")
            if not (np.isfinite(lo) and np.isfinite(hi)):
                raise self._bad(f"{key} map holds NaN or infinite values: expected finite")

    def _check_orm(self, o: object) -> None:
        if o is None:
            return
        if not (isinstance(o, np.ndarray) and o.ndim == 3 and o.shape[2] == 3):
            raise self._bad("orm map: expected an (H, W, 3) array (occlusion, roughness, metallic)")
        if o.dtype not in (np.uint8, np.uint16) and not np.issubdtype(o.dtype, np.floating):
            raise self._bad(f"orm map is {o.dtype}: expected uint8, uint16 or float")
        if np.issubdtype(o.dtype, np.floating):
            bad = int(np.count_nonzero(~np.isfinite(o)))
            if bad:
                raise self._bad(f"orm map: {bad} values NaN or infinite (expected 0..1)")

    def __repr__(self) -> str:
        sizes = ", ".join(f"{k} {w}x{h}" for k, (w, h) in self.map_sizes().items())
        return f"Material({self.name!r}, {sizes}, height_scale={self.height_scale})"

    @property
    def color(self) -> np.ndarray:
        return self._color

    @color.setter
    def color(self, value: np.ndarray) -> None:
        self._check_map("color", value)
        self._color, self._levels = frozen(value), None

    @property
    def orm(self) -> np.ndarray | None:
        """The packed ORM map (decoded now if it was deferred: textures/library.py)."""
        if self._orm_load is not None:
            load, self._orm_load = self._orm_load, None
            o = load()
            self._check_orm(o)
            self._orm = frozen(o)
        return self._orm

    @orm.setter
    def orm(self, value: np.ndarray | None) -> None:
        self._check_orm(value)
        # (a new texture_levels() too: a renderer sees by it that the maps changed)
        self._orm_load = None
        self._orm, self._orm_levels, self._levels = frozen(value), None, None

    def for_shadings(self, shadings: set[str]) -> Material:
        """This material, or, when no render of `shadings` samples the ORM map and it is
        not decoded yet, a copy without it (so that --shading lab never decodes it)."""
        if self._orm_load is None or any(MODELS[s].samples_orm() for s in shadings):
            return self
        m = Material(
            self.name, self._color, self._normal, self._height, self.height_scale,
            self.height_bits, self.description, self.defaults, tiles=self.tiles,
        )  # fmt: skip
        m.pbr_default = self.pbr_default
        return m

    @property
    def normal(self) -> np.ndarray:
        n = self._normal
        return n.full() if isinstance(n, RowMap) else n

    @normal.setter
    def normal(self, value: np.ndarray | RowMap) -> None:
        self._check_map("normal", value)
        self._normal, self._levels = frozen(value), None

    @property
    def height(self) -> np.ndarray:
        h = self._height
        return h.full()[..., 0] if isinstance(h, RowMap) else h

    @height.setter
    def height(self, value: np.ndarray | RowMap) -> None:
        self._check_map("height", value)
        self._height, self._levels = frozen(value), None

    @property
    def flat_normal(self) -> bool:
        """Whether the normal map is the exact flat stand-in (no normal map nor a height to
        derive one from): a renderer may then shade with (0, 0, 1) without sampling it."""
        return _is_flat(self._normal)

    def map_sizes(self) -> dict[str, tuple[int, int]]:
        """(width, height) of each map, without computing any of them."""
        n, h = _rows_of(self._normal), _rows_of(self._height)
        return {
            "color": (self.color.shape[1], self.color.shape[0]),
            "normal": (n.width, n.height),
            "height": (h.width, h.height),
        }

    def texture_levels(self) -> dict[str, TextureData]:
        """The three textures as uploaded (cached): 'color', 'normal', 'height'."""
        if self._levels is None:
            c = array_map(self.color)
            wide = self.color.dtype == np.uint16
            top = 65535.0 if wide else 255.0
            color = texel_levels(
                c.map(lambda a: a.astype(np.float32) / top).bands(),
                c.width,
                c.height,
                4,
                np.uint16 if wide else np.uint8,
                level0=self.color if _U8_EXACT and not wide else None,
            )
            if _is_flat(self._normal):
                normal = FLAT_NORMAL
            else:
                n = _rows_of(self._normal).map(_encode_normal, 4)
                normal = TextureData(
                    "R8G8B8A8_UNORM", texel_levels(n.bands(), n.width, n.height, 4, np.uint8)
                )
            h = _rows_of(self._height).map(lambda a: a.astype(np.float32))
            hdtype = np.uint16 if self.height_bits > 8 else np.uint8
            self._levels = {
                "color": TextureData("R16G16B16A16_UNORM" if wide else "R8G8B8A8_UNORM", color),
                "normal": normal,
                "height": TextureData(
                    "R16_UNORM" if self.height_bits > 8 else "R8_UNORM",
                    texel_levels(h.bands(), h.width, h.height, 1, hdtype),
                ),
            }
        return self._levels

    def orm_texture(self) -> TextureData | None:
        """The ORM map as uploaded (RGBA8, or RGBA16 for a 16-bit or float map; alpha 1), with
        its mips; None without one (cached)."""
        if self.orm is None:
            return None
        if self._orm_levels is None:
            o = self.orm
            dtype = np.uint8 if o.dtype == np.uint8 else np.uint16
            scale = 1.0 if np.issubdtype(o.dtype, np.floating) else float(np.iinfo(o.dtype).max)

            def rows(r0: int, r1: int) -> np.ndarray:  # RGBA float32 a band at a time
                rgba = np.ones((r1 - r0, o.shape[1], 4), np.float32)
                rgba[..., :3] = np.clip(o[r0:r1].astype(np.float32) / scale, 0.0, 1.0)
                return rgba

            m = RowMap(o.shape[1], o.shape[0], 4, rows)
            fmt = "R8G8B8A8_UNORM" if dtype == np.uint8 else "R16G16B16A16_UNORM"
            levels = texel_levels(m.bands(), m.width, m.height, 4, dtype)
            self._orm_levels = TextureData(fmt, levels)
        return self._orm_levels

    def texture_bytes(self) -> int:
        """Bytes of all three textures with their mips, from the map sizes alone."""
        per = {
            "color": self.color.dtype.itemsize * 4,
            "normal": 4,
            "height": 2 if self.height_bits > 8 else 1,
        }
        return sum(
            per[k] * sum(w * h for w, h in level_sizes(*size))
            for k, size in self.map_sizes().items()
        )


def frozen(a: _T) -> _T:
    """An array made read-only (anything else as is): what a Material holds is what the GPU
    got, so `m.color[...] = 0` after a render raises instead of being silently ignored. An
    array that does not own its memory is copied first (freezing a view would leave its
    base writeable); one that does is frozen in place."""
    if not isinstance(a, np.ndarray):
        return a
    own = a.flags.owndata or not (a.flags.writeable or _writeable_base(a))
    out = a if own else a.copy()
    out.flags.writeable = False
    return out


_T = TypeVar("_T")


def _writeable_base(a: np.ndarray) -> bool:
    """Whether the memory under a view can still be written through another name."""
    base = a
    while isinstance(base, np.ndarray) and base.base is not None:
        if base.flags.writeable:
            return True
        base = base.base
    if isinstance(base, np.ndarray):
        return bool(base.flags.writeable)
    try:
        return not memoryview(base).readonly
    except TypeError:
        return True


def _encode_normal(n: np.ndarray) -> np.ndarray:
    """Unit normals -> RGBA in [0,1] (alpha 1); the shader renormalises."""
    out = np.ones(n.shape[:-1] + (4,), np.float32)
    out[..., :3] = encode_normals(n)
    return out

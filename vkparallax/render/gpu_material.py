"""A material on the device (GpuMaterial): uploaded once per Material, shared by every frame
that draws it, dropped by the Renderer's cache with the frames that bind it."""

from __future__ import annotations

import numpy as np

from ..errors import DeviceError
from ..textures import Material, TextureData
from ..vk.context import Context
from ..vk.resources import Image, upload_texture
from .abi import MAX_BANDS
from .fields import HeightField, HeightFields

__all__ = ["ONE_CELL", "GpuMaterial", "field_fits", "orm_views"]

ONE_CELL = TextureData("R8_UNORM", [np.zeros((1, 1, 1), np.uint8)])


def field_fits(ctx: Context, w: int, h: int) -> bool:
    """Whether a w x h height field (16 bytes a cell) fits one storage-buffer binding."""
    return 16 * w * h <= ctx.properties.limits.maxStorageBufferRange


class GpuMaterial:
    """A material on the device: its textures (mipmapped, and single-level copies for the
    quad's magnified and band dispatches), their sizes and formats, the LOD bands, the
    height field (cells + max-mip) and the occlusion ORM textures per height scale."""

    def __init__(self, ctx: Context, material: Material, fields: HeightFields, bands: bool) -> None:
        self.material = material  # keeps id(material) from being reused while cached
        lim = ctx.max_image_dim  # refused before any texel is made
        for k, (w, h) in material.map_sizes().items():
            if max(w, h) > lim:
                raise DeviceError(
                    f"cannot upload material {material.name}: its {k} map is {w}x{h} "
                    f"texels, more than the {lim} a side {ctx.info.name} takes"
                )
        self.source = material.texture_levels()  # (a map assigned later: another)
        levels = dict(self.source)
        # --shading pbr: the ORM map, mipmapped and with single levels as the other maps (a
        # material without one binds the renderer's 1x1 white instead)
        orm = material.orm_texture()
        if orm is not None:
            levels["orm"] = orm
        self.orm16 = orm is not None and orm.format == "R16G16B16A16_UNORM"
        # single-level textures (F_MAG: level 0; with `bands`, F_BAND: every level)
        self.images = {
            k: upload_texture(ctx, t.format, t.levels).with_single_levels(copies=bands)
            for k, t in levels.items()
        }
        self.sizes = {k: t.size for k, t in levels.items()}
        self.shared_lod = len(set(self.sizes.values())) == 1
        self.height16 = levels["height"].format == "R16_UNORM"
        self.color16 = levels["color"].format == "R16G16B16A16_UNORM"
        self.orm = self.images.get("orm")
        self.orm_size = (1, 1) if orm is None else orm.size
        # LOD bands (glsl/classify.comp): one per level of the largest map where the three
        # maps have one size (one LOD for all three), else band 0 only (every map's LOD < 1)
        self.levels = max(len(t.levels) for t in levels.values())
        self.n_bands = (min(self.levels, MAX_BANDS) if self.shared_lod else 1) if bands else 0
        # the height map as bilinear cells + max-mip (cone, exact), shared by content; a
        # field over the device's storage-buffer range (lavapipe: 128 MB = 8 M texels)
        # cannot be bound: a one-cell stand-in is, and cone/exact are refused (_frame)
        self.fields = fields
        # --shading pbr with environment occlusion: the ORM texture with the visibility in
        # its alpha, per height scale (Renderer._occlusion_orm)
        self.occlusion: dict[float, Image] = {}
        fits = field_fits(ctx, *self.sizes["height"])
        self.field_held = True
        self.field: HeightField = fields.acquire(levels["height"] if fits else ONE_CELL)

    def destroy(self) -> None:
        for img in [*self.images.values(), *self.occlusion.values()]:
            img.destroy()
        self.occlusion.clear()
        if self.field_held:  # (destroy runs once; the field is the pool's after)
            self.fields.release(self.field)
            self.field_held = False


def orm_views(mat: GpuMaterial, orm: Image | None) -> tuple[Image | None, dict]:
    """(the ORM texture a frame binds, the material's textures with it): the material's
    own, or `orm` (with environment occlusion: the visibility in its alpha)."""
    if orm is None:
        return mat.orm, mat.images
    return orm, mat.images | {"orm": orm}

"""The OpenGL peer: the same parallax occlusion mapping as a fragment shader on the quad of spec §1
drawn as two triangles through moderngl, in a headless EGL context on the same device
(llvmpipe with Mesa). It is the alternative a user would reach for, written to be fast
(peer_glsl.py says how); the benchmark times it exactly like the Vulkan path (wall time of
parameter write -> clear + draw -> readback into a preallocated array, GPU time from GL timer
queries) and compares its image with the Vulkan one, so speed is compared at equal image
quality.

moderngl comes with the `bench` extra: `open_peer()` returns None
and a reason when it is missing or no context can be made, and the benchmark says so."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from ..extras import ExtraMissing, require
from ..hits import Hits
from ..scene import Scene
from ..textures import Material
from . import peer_glsl

if TYPE_CHECKING:
    import moderngl

_FORMATS = {"R8G8B8A8_UNORM": (4, "f1"), "R8_UNORM": (1, "f1"), "R16_UNORM": (1, "nu2")}
"""Vulkan format name -> (components, moderngl dtype): the same UNORM texel formats."""
_FORMATS |= {"R16G16B16A16_SFLOAT": (4, "f2")}  # (the flat normal: textures/material.py)


class GLPeer:
    """A moderngl context, the peer program and per-(material, size) resources."""

    def __init__(self, ctx: moderngl.Context) -> None:
        import moderngl

        self.mgl = moderngl
        self.ctx = ctx
        self.renderer = ctx.info.get("GL_RENDERER", "?")
        self.version = ctx.info.get("GL_VERSION", "?")
        self.module_version = getattr(moderngl, "__version__", "?")
        self._programs: dict[
            tuple[int, bool, str, bool], tuple[moderngl.Program, moderngl.VertexArray]
        ] = {}
        self.quad = ctx.buffer(peer_glsl.QUAD.tobytes())
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
        self.program(peer_glsl.F_PARALLAX | peer_glsl.F_BUMP)  # fail early if it cannot build
        self.params = np.zeros((), peer_glsl.PEER_DTYPE)
        self.ubo = ctx.buffer(reserve=peer_glsl.PEER_DTYPE.itemsize)
        self.query = None
        try:
            self.query = ctx.query(time=True)
        except Exception:  # no timer queries: GPU time is reported as None
            self.query = None
        self._textures: dict[int, tuple[Material, dict, dict]] = {}
        self._fbos: dict[tuple[int, int, bool], tuple[moderngl.Framebuffer, np.ndarray]] = {}
        self.last_gpu_ms: float | None = None
        self.last_wall_ms: float = 0.0

    def program(
        self, flag_bits: int, shared_lod: bool = True, method: str = "pom", hits: bool = False
    ) -> tuple[moderngl.Program, moderngl.VertexArray]:
        """(program, vertex array) for one set of feature bits (and whether one LOD serves
        all three maps, the marching method, hit output), compiled on first use."""
        key = (flag_bits, shared_lod, method, hits)
        entry = self._programs.get(key)
        if entry is None:
            prog = self.ctx.program(
                vertex_shader=peer_glsl.vertex_source(flag_bits),
                fragment_shader=peer_glsl.fragment_source(flag_bits, shared_lod, method, hits),
            )
            block = prog["Params"]
            if not isinstance(block, self.mgl.UniformBlock):
                raise RuntimeError(f"peer Params is a {type(block).__name__}, not a uniform block")
            size = block.size
            if size != peer_glsl.PEER_DTYPE.itemsize:
                raise RuntimeError(
                    f"peer uniform block is {size} bytes, PEER_DTYPE "
                    f"{peer_glsl.PEER_DTYPE.itemsize}: fix vkparallax/bench/peer_glsl.py"
                )
            vao = self.ctx.vertex_array(prog, [(self.quad, "2f", "xz")])
            entry = self._programs[key] = (prog, vao)
        return entry

    @property
    def timer_reliable(self) -> bool:
        """GL timer queries time the draw on a GPU; llvmpipe bins the draw at the call and
        rasterises at the readback, outside the query (measured: ~3 ms of a 200 ms frame),
        so its timer value is not the work and is not reported."""
        sw = any(s in self.renderer.lower() for s in ("llvmpipe", "softpipe", "swrast"))
        return self.query is not None and not sw

    def gpu_ms_if_reliable(self) -> float | None:
        return self.last_gpu_ms if self.timer_reliable else None

    def _material(self, material: Material) -> tuple[dict, dict]:
        entry = self._textures.get(id(material))
        if entry is None:
            texs, sizes = {}, {}
            for key, t in material.texture_levels().items():
                comps, dtype = _FORMATS[t.format]
                w, h = t.size
                tex = self.ctx.texture((w, h), comps, dtype=dtype)
                tex.repeat_x = tex.repeat_y = True
                tex.build_mipmaps(0, len(t.levels) - 1)
                for i, lv in enumerate(t.levels):
                    lh, lw = lv.shape[:2]
                    tex.write(np.ascontiguousarray(lv).tobytes(), viewport=(0, 0, lw, lh), level=i)
                tex.filter = (self.mgl.LINEAR_MIPMAP_LINEAR, self.mgl.LINEAR)
                tex.anisotropy = 1.0
                texs[key], sizes[key] = tex, t.size
            entry = self._textures[id(material)] = (material, texs, sizes)
        return entry[1], entry[2]

    def _target(
        self, w: int, h: int, hits: bool = False
    ) -> tuple[moderngl.Framebuffer, np.ndarray]:
        t = self._fbos.get((w, h, hits))
        if t is None:
            # colour only: no depth buffer to clear (depth test is off); hits: RGBA32F
            rb = self.ctx.renderbuffer((w, h), 4, dtype="f4" if hits else "f1")
            fbo = self.ctx.framebuffer(color_attachments=[rb])
            buf = np.empty((h, w, 4), np.float32 if hits else np.uint8)
            t = self._fbos[(w, h, hits)] = (fbo, buf)
        return t

    def _draw(self, scene: Scene, material: Material, dst: np.ndarray, hits: bool) -> None:
        why = peer_glsl.unsupported(scene)
        if why:
            raise ValueError(f"the GL peer cannot draw this scene: {why}")
        texs, sizes = self._material(material)
        fbo, _ = self._target(scene.width, scene.height, hits)
        flag_bits, shared = peer_glsl.flags(scene), peer_glsl.shared_lod(sizes)
        _, vao = self.program(flag_bits, shared, scene.method, hits)
        t0 = time.perf_counter()
        hs = material.height_scale if scene.height_scale is None else scene.height_scale
        peer_glsl.pack(self.params, scene, height_scale=hs, sizes=sizes)
        self.ubo.write(self.params.tobytes())
        self.ubo.bind_to_uniform_block(0)
        texs["color"].use(1)
        texs["normal"].use(2)
        texs["height"].use(3)
        fbo.use()
        fbo.viewport = (0, 0, scene.width, scene.height)
        bg = (0.0, 0.0, 0.0) if hits else scene.background
        fbo.clear(bg[0], bg[1], bg[2], 0.0 if hits else 1.0)
        # Seen from below (or edge-on) the quad shows nothing: background only (spec §1).
        draw = scene.eye[1] > 0
        if self.query is not None:
            with self.query:
                if draw:
                    vao.render(self.mgl.TRIANGLE_STRIP, vertices=4)
        elif draw:
            vao.render(self.mgl.TRIANGLE_STRIP, vertices=4)
        fbo.read_into(dst, components=4, dtype="f4" if hits else "f1")
        self.last_wall_ms = (time.perf_counter() - t0) * 1e3
        self.last_gpu_ms = self.query.elapsed * 1e-6 if self.query is not None else None

    def render(
        self, scene: Scene, material: Material, *, out: np.ndarray | None = None
    ) -> np.ndarray:
        """One frame as (H, W, 4) uint8 RGBA; sets last_wall_ms/last_gpu_ms. The timed span
        (like the Vulkan frame's) ends with the pixels read into a preallocated array: `out`
        when given (C-contiguous (H, W, 4) uint8), else the peer's own, which is then copied
        into the fresh array returned (after the timed span)."""
        _, buf = self._target(scene.width, scene.height)
        dst = buf if out is None else out
        self._draw(scene, material, dst, hits=False)
        return buf.copy() if out is None else out

    def render_hits(self, scene: Scene, material: Material) -> Hits:
        """The frame's hits (uv, depth; image = the colour frame), as the Vulkan renderer's
        render_hits, so the peer's error against the exact hit is measured the same way."""
        image = self.render(scene, material)
        _, buf = self._target(scene.width, scene.height, hits=True)
        self._draw(scene, material, buf, hits=True)
        mask = buf[..., 3] > 0
        uv = np.where(mask[..., None], buf[..., :2], np.nan).astype(np.float32)
        depth = np.where(mask, buf[..., 2], np.nan).astype(np.float32)
        return Hits(image=image, uv=uv, depth=depth, mask=mask)

    def close(self) -> None:
        for _, texs, _ in self._textures.values():
            for t in texs.values():
                t.release()
        for fbo, _ in self._fbos.values():
            for rb in fbo.color_attachments:
                rb.release()
            fbo.release()
        for prog, vao in self._programs.values():
            vao.release()
            prog.release()
        self.quad.release()
        self._textures.clear()
        self._fbos.clear()
        self._programs.clear()
        self.ctx.release()


def open_peer() -> tuple[GLPeer | None, str]:
    """The peer, or None and why not ('not installed' when moderngl is missing)."""
    try:
        moderngl = require("moderngl", "the GL peer")
    except ExtraMissing:
        return None, "not installed"
    try:
        ctx = moderngl.create_standalone_context(backend="egl", require=450)
    except Exception as e:
        return None, f"no EGL context ({type(e).__name__}: {str(e).splitlines()[0][:80]})"
    try:
        return GLPeer(ctx), ""
    except Exception as e:
        ctx.release()
        return None, f"peer failed ({type(e).__name__}: {str(e).splitlines()[0][:80]})"

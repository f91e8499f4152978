"""The OpenGL peer's shaders: parallax occlusion mapping as a good GL programmer writes it.

The quad (spec §1) is drawn as real geometry (four vertices, two triangles, depth test off), so only
the pixels it covers are shaded; the rasteriser's pixel-centre coverage is the compute
shader's "the ray meets the quad" test. Everything affine in the world position is computed
per vertex and interpolated (perspective-correct interpolation is exact for those): the
tangent-space eye vector E = eye - p (its z is eye.y, constant over the plane y = 0), and from
it uv = uv(eye) - E.xy * tiling / 2 and the parallax offset at full depth -E.xy / E.z *
height_scale. Per fragment only what is not affine: normalize(E), the sample count
mix(max, min, E.z) (Tatarchuk/Zink), and the texture footprint, from the hardware's uv
derivatives (dFdx/dFdy of the interpolated uv, per 2x2 quad). The march and the shading are the
compute shader's own files (glsl/march.glsl on glsl/march_plane.glsl's ray, glsl/shade.glsl),
included verbatim (their own #include lines dropped: the peer declares what they use).

Feature switches are compile-time (#define FLAGS, one program per flag set), like the compute
shader's specialization constants. The peer has its own parameter block (`PEER_DTYPE`, `pack`)
from the public scene maths (vkparallax.scene.camera, light_dir), so it does not move when the
compute shader's block is reorganised. The benchmark compares the two images (PSNR) on every
point, and a test fails when they drift apart. How it was made fast: docs/bench.md."""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import numpy as np

from ..camera import camera, light_dir
from ..render.abi import (
    F_BUMP,
    F_FIXED_STEP,
    F_PARALLAX,
    F_PHONG,
    F_SAMPLES_FOOTPRINT,
    F_SPECULAR,
    METHOD_IDS,
)
from ..render.params import flags as shader_flags
from ..render.params import pack_shared
from ..scene import Scene

_V3F = ("<f4", (3,))
_V2F = ("<f4", (2,))
PEER_DTYPE = np.dtype(
    [
        ("mvp", ("<f4", (4, 4))),  # column-major (std140 mat4)
        ("eye", _V3F),
        ("tiling", "<f4"),
        ("light", _V3F),
        ("height_scale", "<f4"),
        ("background", _V3F),
        ("ambient", "<f4"),
        ("color_size", _V2F),
        ("normal_size", _V2F),
        ("height_size", _V2F),
        ("uv_eye", _V2F),  # uv of the point under the eye: uv = uv_eye - E.xy * tiling / 2
        ("diffuse", "<f4"),
        ("specular_strength", "<f4"),
        ("shininess", "<f4"),
        ("step_size", "<f4"),
        ("min_samples", "<i4"),
        ("max_samples", "<i4"),
        ("refine_steps", "<i4"),  # relief: bisections after the layer search
        ("pad1", "<i4"),
    ]
)
"""The peer's std140 block, tightly packed (vec3 + float and vec2 + vec2 share 16 bytes)."""

QUAD = np.array([[-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0], [1.0, 1.0]], np.float32)
"""The corners (x, z) of spec §1's quad on y = 0, drawn as a triangle strip (two triangles)."""


METHODS = ("pom", "relief")
"""The peer's marching methods: POM, and relief-style binary refinement after the same layer
search (what a good GL programmer adds when POM's linear intersection is not close enough)."""


def unsupported(scene: Scene) -> str:
    """'' when the peer draws `scene`, else what it lacks (the peer is POM or relief)."""
    if scene.method not in METHODS:
        return "pom or relief only"
    if scene.shading != "lab":
        return "lab shading only"
    if scene.shadows != "off":
        return "no --shadows"
    if scene.silhouette:
        return "no --silhouette"
    if scene.samples_from != "angle":
        return "no --samples-from footprint"
    return ""


def flags(scene: Scene) -> int:
    """The compute shader's feature bits, restricted to the ones the peer implements."""
    return shader_flags(scene) & (F_BUMP | F_PARALLAX | F_SPECULAR | F_PHONG | F_FIXED_STEP)


def mvp(scene: Scene) -> np.ndarray:
    """4x4 world -> clip matrix of spec §1's pinhole camera: pixel (i, j)'s centre is the ray
    through ((2(i+0.5)/W - 1)·a·t, (1 - 2(j+0.5)/H)·t). Clip y is flipped so that image row j
    is framebuffer row j (row 0 first in memory): the readback needs no flip. The near plane
    is nearer than any visible point of the plane y = 0 (depth >= eye.y / |ray| for the
    steepest pixel ray) and the far plane farther than every corner."""
    cam = camera(scene)
    t, a = cam.tan_half_fov, cam.aspect
    e = cam.eye
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = cam.right, cam.up, -cam.forward
    view[:3, 3] = -view[:3, :3] @ e
    corners = np.array([[x, 0.0, z] for x in (-1, 1) for z in (-1, 1)])
    far = 2.0 * float(np.max(np.linalg.norm(corners - e, axis=1))) + 1.0
    near = 0.5 * abs(float(e[1])) / math.sqrt(1.0 + t * t * (1.0 + a * a))
    near = max(min(near, far * 1e-3), 1e-6)
    proj = np.zeros((4, 4))
    proj[0, 0] = 1.0 / (a * t)
    proj[1, 1] = -1.0 / t  # flipped: image row 0 = framebuffer row 0
    proj[2, 2] = (far + near) / (near - far)
    proj[2, 3] = 2.0 * far * near / (near - far)
    proj[3, 2] = -1.0
    return proj @ view


def pack(out: np.ndarray, scene: Scene, *, height_scale: float, sizes: dict) -> None:
    """Write `scene` into `out`, a PEER_DTYPE record."""
    lw = light_dir(scene)
    out["mvp"] = mvp(scene).T  # column-major
    pack_shared(out, scene, height_scale=height_scale, sizes=sizes, light=lw)
    ex, _, ez = scene.eye
    out["eye"] = scene.eye
    out["uv_eye"] = ((ex + 1.0) * 0.5 * scene.tiling, (ez + 1.0) * 0.5 * scene.tiling)
    out["min_samples"] = scene.min_samples
    out["max_samples"] = scene.max_samples
    out["refine_steps"] = scene.refine_steps
    out["pad1"] = 0


_GLSL_TYPES = {
    ("<f4", ()): "float",
    ("<i4", ()): "int",
    ("<f4", (2,)): "vec2",
    ("<f4", (3,)): "vec3",
    ("<f4", (4, 4)): "mat4",
}

_VERTEX = """
layout(location = 0) in vec2 xz;
out vec3 v_e;  // tangent-space eye vector eye - p (T = +x, B = +z, N = +y), unnormalised
void main() {
    gl_Position = P.mvp * vec4(xz.x, 0.0, xz.y, 1.0);
    v_e = vec3(P.eye.x - xz.x, P.eye.z - xz.y, P.eye.y);
}
"""

# Texture footprint: without parallax the final uv is the interpolated one, so plain texture()
# with the hardware's implicit derivatives is exact, and it is llvmpipe's cheapest path (one LOD
# per 2x2 quad; an explicit LOD or gradient is taken per pixel: measured 20 vs 30 ms per 1080p
# frame). With parallax the samples sit at shifted uvs in non-uniform control flow, where
# implicit derivatives are undefined and would see the shift: the footprint is that of uv0
# (Tatarchuk), from dFdx/dFdy, as an explicit LOD computed once per distinct texture size
# (SHARED_LOD: all three maps the same size, one log2 per pixel instead of three).
_FRAGMENT = """
layout(binding = 1) uniform sampler2D color_map;
layout(binding = 2) uniform sampler2D normal_map;
layout(binding = 3) uniform sampler2D height_map;
in vec3 v_e;
out vec4 frag;

bool has(int f) { return (FLAGS & f) != 0; }

float lod_for(vec2 duvdx, vec2 duvdy, vec2 size) {
    vec2 a = duvdx * size;
    vec2 b = duvdy * size;
    return 0.5 * log2(max(dot(a, a), dot(b, b)));
}

float height_at(vec2 uv, float lod) { return textureLod(height_map, uv, lod).r; }

#include_shared

void main() {
    vec2 uv0 = P.uv_eye - v_e.xy * (0.5 * P.tiling);
    vec3 e = normalize(v_e);
    vec3 albedo, ns = vec3(0.0, 0.0, 1.0);
    if (has(F_PARALLAX)) {
        vec2 dx = dFdx(uv0), dy = dFdy(uv0);
        float lod_h = lod_for(dx, dy, P.height_size);
#ifdef SHARED_LOD
        float lod_c = lod_h, lod_n = lod_h;
#else
        float lod_c = lod_for(dx, dy, P.color_size), lod_n = lod_for(dx, dy, P.normal_size);
#endif
        vec2 offset_max = v_e.xy * (-P.height_scale / P.eye.y);  // -E.xy / E.z * scale
        int n;
        if (has(F_FIXED_STEP)) {
            n = int(ceil(1.0 / P.step_size - 1e-4));
        } else {
            n = int(floor(mix(float(P.max_samples), float(P.min_samples), e.z) + 0.5));
        }
        MarchRay ray = plane_ray(uv0, offset_max, e.z, max(n, 1), lod_h);
        float f = march_ray(ray);  // pom or relief: METHOD
        vec2 uv = uv0 + f * offset_max;
#ifdef OUT_HITS
        frag = vec4(uv, f * P.height_scale, 1.0);
        return;
#endif
        albedo = textureLod(color_map, uv, lod_c).rgb;
        if (has(F_BUMP)) ns = normalize(textureLod(normal_map, uv, lod_n).xyz * 2.0 - 1.0);
    } else {
#ifdef OUT_HITS
        frag = vec4(uv0, 0.0, 1.0);
        return;
#endif
        albedo = texture(color_map, uv0).rgb;
        if (has(F_BUMP)) ns = normalize(texture(normal_map, uv0).xyz * 2.0 - 1.0);
    }
    vec3 c = shade(albedo, ns, P.light, e, 1.0);
    frag = vec4(clamp(c, 0.0, 1.0), 1.0);
}
"""


def uniform_block(dtype: np.dtype = PEER_DTYPE) -> str:
    """The std140 `Params` block written from the dtype (one definition of the layout)."""
    lines = ["layout(std140, binding = 0) uniform Params {"]
    if dtype.names is None or dtype.fields is None:
        raise TypeError(f"the uniform block needs a structured dtype, not {dtype}")
    for name in dtype.names:
        sub = dtype.fields[name][0]
        glsl = _GLSL_TYPES[(sub.base.str, sub.shape)]
        lines.append(f"    {glsl} {name};")
    lines.append("} P;")
    return "\n".join(lines)


def _header(
    flag_bits: int, shared_lod: bool = False, method: str = "pom", hits: bool = False
) -> str:
    consts = "\n".join(
        f"const int {n} = {v};"
        for n, v in (
            ("F_BUMP", F_BUMP),
            ("F_PARALLAX", F_PARALLAX),
            ("F_SPECULAR", F_SPECULAR),
            ("F_PHONG", F_PHONG),
            ("F_FIXED_STEP", F_FIXED_STEP),
            ("F_SAMPLES_FOOTPRINT", F_SAMPLES_FOOTPRINT),
            *((f"M_{m.upper()}", i) for m, i in METHOD_IDS.items()),
            ("METHOD", METHOD_IDS[method]),
        )
    )
    head = f"#version 450 core\n#define FLAGS {int(flag_bits)}\n"
    if shared_lod:
        head += "#define SHARED_LOD\n"
    if hits:  # the hit's uv and depth instead of the colour (a float target), for quality
        head += "#define OUT_HITS\n"
    return f"{head}{uniform_block()}\n{consts}\n"


def vertex_source(flag_bits: int = 0) -> str:
    """The vertex shader (the same for every flag set)."""
    return _header(flag_bits) + _VERTEX


def fragment_source(
    flag_bits: int, shared_lod: bool = False, method: str = "pom", hits: bool = False
) -> str:
    """The fragment shader for one set of feature bits; shared_lod: the three maps have one
    size, so one LOD serves them all; method: pom or relief; hits: write the hit (uv, depth)
    instead of the colour."""
    files = ["constants.glsl", "march_plane.glsl", "march.glsl", "shade.glsl"]
    shared = "\n".join(shared_glsl(name) for name in files)
    head = _header(flag_bits, shared_lod, method, hits)
    return head + _FRAGMENT.replace("#include_shared\n", shared)


def shared_lod(sizes: dict) -> bool:
    """True when colour, normal and height maps have one size (one LOD serves all three)."""
    return len({tuple(sizes[k]) for k in ("color", "normal", "height")}) == 1


def shared_glsl(name: str) -> str:
    """A GLSL include of the compute shader (glsl/NAME), as shipped in the package."""

    try:
        text = resources.files("vkparallax.glsl").joinpath(name).read_text()
    except (FileNotFoundError, ModuleNotFoundError):
        text = (Path(__file__).resolve().parents[2] / "glsl" / name).read_text()
    return "\n".join(ln for ln in text.splitlines() if not ln.startswith("#include "))

"""The OpenGL peer's shaders: glsl/render.comp and its includes (as of the first POM shader)
ported to a fragment shader on a full-screen triangle, the version a user would write. Same
camera (SPEC §1 pinhole), same analytic ray-differential LOD, same POM loop and shading; one
fragment per pixel instead of one invocation. Like the compute shader's specialization
constants, the feature switches are compile-time (#define FLAGS, one program per flag set), so
neither side pays for code a frame does not use.

The peer has its own parameter block and packing (`PEER_DTYPE`, `pack`) from the public scene
maths (vkparallax.scene.camera, light_dir), so it does not move when the compute shader's
block is reorganised. The benchmark compares the two images (PSNR) on every point and a test
fails when they drift apart."""

from __future__ import annotations

import numpy as np

from ..camera import camera, light_dir
from ..render.abi import F_BUMP, F_FIXED_STEP, F_PARALLAX, F_PHONG, F_SPECULAR
from ..render.params import flags as shader_flags
from ..render.params import pack_shared
from ..scene import Scene

_V3F = ("<f4", (3,))
_V2F = ("<f4", (2,))
PEER_DTYPE = np.dtype(
    [
        ("eye", _V3F),
        ("tan_half_fov", "<f4"),
        ("cam_forward", _V3F),
        ("aspect", "<f4"),
        ("cam_right", _V3F),
        ("height_scale", "<f4"),
        ("cam_up", _V3F),
        ("tiling", "<f4"),
        ("light", _V3F),
        ("ambient", "<f4"),
        ("background", _V3F),
        ("diffuse", "<f4"),
        ("color_size", _V2F),
        ("normal_size", _V2F),
        ("height_size", _V2F),
        ("specular_strength", "<f4"),
        ("shininess", "<f4"),
        ("step_size", "<f4"),
        ("max_lod", "<f4"),
        ("width", "<i4"),
        ("height", "<i4"),
        ("min_samples", "<i4"),
        ("max_samples", "<i4"),
        ("pad0", "<i4"),
        ("pad1", "<i4"),
    ]
)
"""The peer's std140 block, tightly packed (vec3 + float and vec2 + vec2 share 16 bytes)."""


def unsupported(scene: Scene) -> str:
    """'' when the peer draws `scene`, else what it lacks (the peer is plain POM)."""
    if scene.method != "pom":
        return "pom only"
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


def pack(
    out: np.ndarray, scene: Scene, *, height_scale: float, sizes: dict, max_lod: float = 16.0
) -> None:
    """Write `scene` into `out`, a PEER_DTYPE record."""
    cam = camera(scene)
    lw = light_dir(scene)
    out["eye"] = cam.eye
    out["tan_half_fov"] = cam.tan_half_fov
    out["cam_forward"] = cam.forward
    out["aspect"] = cam.aspect
    out["cam_right"] = cam.right
    out["cam_up"] = cam.up
    pack_shared(out, scene, height_scale=height_scale, sizes=sizes, light=lw)
    out["max_lod"] = max_lod
    out["width"] = scene.width
    out["height"] = scene.height
    out["min_samples"] = scene.min_samples
    out["max_samples"] = scene.max_samples
    out["pad0"] = out["pad1"] = 0


VERTEX = """#version 450 core
// A single triangle covering the viewport; no vertex buffer.
void main() {
    vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
    gl_Position = vec4(p, 0.0, 1.0);
}
"""

_GLSL_TYPES = {
    ("<f4", ()): "float",
    ("<i4", ()): "int",
    ("<f4", (2,)): "vec2",
    ("<f4", (3,)): "vec3",
}

# Ported from glsl/camera.glsl, sampling.glsl and render.comp; the march and the shading are
# the compute shader's own files (glsl/march_pom.glsl, glsl/shade.glsl), included verbatim.
_BODY = """
layout(binding = 1) uniform sampler2D color_map;
layout(binding = 2) uniform sampler2D normal_map;
layout(binding = 3) uniform sampler2D height_map;
out vec4 frag;

bool has(int f) { return (FLAGS & f) != 0; }

vec3 pixel_dir(vec2 ij) {
    vec2 ndc = vec2((2.0 * (ij.x + 0.5) / float(P.width) - 1.0) * P.aspect,
                    1.0 - 2.0 * (ij.y + 0.5) / float(P.height)) * P.tan_half_fov;
    return normalize(P.cam_forward + ndc.x * P.cam_right + ndc.y * P.cam_up);
}

bool plane_uv(vec3 dir, out vec2 uv, out vec3 p) {
    if (P.eye.y <= 0.0 || dir.y >= -1e-6) return false;
    float s = -P.eye.y / dir.y;
    p = P.eye + s * dir;
    uv = (p.xz + 1.0) * 0.5 * P.tiling;
    return true;
}

float lod_for(vec2 duvdx, vec2 duvdy, vec2 size) {
    vec2 a = duvdx * size;
    vec2 b = duvdy * size;
    return 0.5 * log2(max(dot(a, a), dot(b, b)));
}

float height_at(vec2 uv, float lod) { return textureLod(height_map, uv, lod).r; }

#include_shared

void main() {
    // Framebuffer row y holds image row j = y (top row first in memory), so the readback
    // needs no flip: pixel (i, j) is at gl_FragCoord = (i + 0.5, j + 0.5).
    vec2 ij = gl_FragCoord.xy - 0.5;
    vec3 dir = pixel_dir(ij);
    vec2 uv0;
    vec3 p;
    bool hit = plane_uv(dir, uv0, p) && all(lessThanEqual(abs(p.xz), vec2(1.0)));
    if (!hit) {
        frag = vec4(P.background, 1.0);
        return;
    }
    vec2 uvx, uvy;
    vec3 px;
    bool okx = plane_uv(pixel_dir(ij + vec2(1.0, 0.0)), uvx, px);
    bool oky = plane_uv(pixel_dir(ij + vec2(0.0, 1.0)), uvy, px);
    float lod_c = P.max_lod, lod_n = P.max_lod, lod_h = P.max_lod;
    if (okx && oky) {
        vec2 dx = uvx - uv0, dy = uvy - uv0;
        lod_c = lod_for(dx, dy, P.color_size);
        lod_n = lod_for(dx, dy, P.normal_size);
        lod_h = lod_for(dx, dy, P.height_size);
    }
    vec3 ew = normalize(P.eye - p);
    vec3 e = vec3(ew.x, ew.z, ew.y);
    float f = 0.0;
    vec2 uv = uv0;
    if (has(F_PARALLAX)) {
        vec2 offset_max = -e.xy / e.z * P.height_scale;
        int n;
        if (has(F_FIXED_STEP)) {
            n = int(ceil(1.0 / P.step_size - 1e-4));
        } else {
            n = int(floor(mix(float(P.max_samples), float(P.min_samples), e.z) + 0.5));
        }
        n = max(n, 1);
        f = march_pom(uv0, offset_max, n, lod_h);
        uv = uv0 + f * offset_max;
    }
    vec3 albedo = textureLod(color_map, uv, lod_c).rgb;
    vec3 ns = vec3(0.0, 0.0, 1.0);
    if (has(F_BUMP)) ns = normalize(textureLod(normal_map, uv, lod_n).xyz * 2.0 - 1.0);
    vec3 c = shade(albedo, ns, P.light, e, 1.0);
    frag = vec4(clamp(c, 0.0, 1.0), 1.0);
}
"""


def uniform_block(dtype: np.dtype = PEER_DTYPE) -> str:
    """The std140 `Params` block written from the dtype (one definition of the layout)."""
    lines = ["layout(std140, binding = 0) uniform Params {"]
    for name in dtype.names:
        sub = dtype.fields[name][0]
        glsl = _GLSL_TYPES[(sub.base.str, sub.shape)]
        lines.append(f"    {glsl} {name};")
    lines.append("} P;")
    return "\n".join(lines)


def fragment_source(flag_bits: int) -> str:
    """The fragment shader for one set of feature bits."""
    consts = "\n".join(
        f"const int {n} = {v};"
        for n, v in (
            ("F_BUMP", F_BUMP),
            ("F_PARALLAX", F_PARALLAX),
            ("F_SPECULAR", F_SPECULAR),
            ("F_PHONG", F_PHONG),
            ("F_FIXED_STEP", F_FIXED_STEP),
        )
    )
    shared = "\n".join(shared_glsl(name) for name in ("march_pom.glsl", "shade.glsl"))
    return (
        f"#version 450 core\n#define FLAGS {int(flag_bits)}\n"
        + uniform_block()
        + "\n"
        + consts
        + "\n"
        + _BODY.replace("#include_shared\n", shared)
    )


def shared_glsl(name: str) -> str:
    """A GLSL include of the compute shader (glsl/NAME), as shipped in the package."""
    from importlib import resources
    from pathlib import Path

    try:
        return resources.files("vkparallax.glsl").joinpath(name).read_text()
    except (FileNotFoundError, ModuleNotFoundError):
        return (Path(__file__).resolve().parents[2] / "glsl" / name).read_text()

"""The closed shapes against answers computed here from first principles, for both renderers
(the numpy reference and the Vulkan shader): a height of 1 everywhere is the undisplaced
analytic shape under the lab shading of spec §2; a height of 0 everywhere is that shape shrunk
by exactly height_scale * R; bricks give a sphere a bricked outline in mode 3 and a circle in
mode 2; a tiling material shows no line on the uv seams.

The analytic shapes here (ray-sphere, slab, ray-cylinder, the torus quartic solved by
numpy.roots per ray) share nothing with either renderer but the camera of spec §1."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vkparallax import reference
from vkparallax.camera import camera, light_dir, pixel_rays
from vkparallax.reference import image_metrics
from vkparallax.reference.synthetic import make_material
from vkparallax.scene import Scene

SHAPES = ("sphere", "cube", "cylinder", "torus")
BACKENDS = ("reference", "vulkan")
BOUND = {"sphere": 1.0, "cube": math.sqrt(3.0), "cylinder": math.sqrt(2.0), "torus": 1.4}
REPEAT = {  # R, the world length of one repeat on the reference line, for tiling t
    "sphere": lambda t: math.pi / t,
    "cube": lambda t: 2.0 / t,
    "cylinder": lambda t: 2 * math.pi / (3 * t),
    "torus": lambda t: 0.4 * math.pi / t,
}
ALBEDO = (200, 160, 120)
W, H = 96, 72


def preview(shape: str, **kw: object) -> Scene:
    """The preview camera of spec §6, given explicitly (works whatever the defaults)."""
    e = 3 * BOUND[shape] * np.array([1.0, 1.0, 2.0]) / math.sqrt(6.0)
    base = dict(width=W, height=H, eye=tuple(e), target=(0.0, 0.0, 0.0), fov=45.0, shape=shape)
    base.update(kw)
    return Scene(**base)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def hits_of(renderer):
    def run(backend: str, scene: Scene, material: object) -> object:
        if backend == "reference":
            return reference.render(scene, material, method="exact", progress=False)
        return renderer.render_hits(scene.replace(method="exact"), material)

    return run


# -- the analytic shapes -------------------------------------------------------------------------
def _quadratic(a, b, c):
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        sq = np.sqrt(disc)
        return np.where(disc >= 0, (-b - sq) / (2 * a), np.nan), np.where(
            disc >= 0, (-b + sq) / (2 * a), np.nan
        )


def _first(ts: list[np.ndarray]) -> np.ndarray:
    """Smallest positive finite candidate per ray (NaN if none)."""
    c = np.stack(ts, -1)
    c = np.where(np.isfinite(c) & (c > 0), c, np.inf)
    m = c.min(-1)
    return np.where(np.isfinite(m), m, np.nan)


def analytic_hit(shape: str, eye: np.ndarray, d: np.ndarray, s: float = 1.0):
    """(t, outward normal) of rays (N, 3) on the shape of size s: sphere radius s, cube half
    side s, cylinder radius and half height s, torus (major radius 1) tube radius s."""
    n = len(d)
    if shape == "sphere":
        t0, _ = _quadratic(np.ones(n), 2 * d @ eye, np.full(n, eye @ eye - s * s))
        t = _first([t0])
        p = eye + t[:, None] * d
        return t, p / s
    if shape == "cube":
        cands, normals = [], []
        for k in range(3):
            for sign in (1.0, -1.0):
                with np.errstate(divide="ignore", invalid="ignore"):
                    tk = (sign * s - eye[k]) / d[:, k]
                p = eye + tk[:, None] * d
                others = [j for j in range(3) if j != k]
                on = np.all(np.abs(p[:, others]) <= s, -1) & (d[:, k] * sign < 0)
                cands.append(np.where(on, tk, np.nan))
                nv = np.zeros(3)
                nv[k] = sign
                normals.append(nv)
        c = np.stack(cands, -1)
        c = np.where(np.isfinite(c) & (c > 0), c, np.inf)
        idx = c.argmin(-1)
        t = c[np.arange(n), idx]
        t = np.where(np.isfinite(t), t, np.nan)
        return t, np.array(normals)[idx]
    if shape == "cylinder":
        a = d[:, 0] ** 2 + d[:, 2] ** 2
        b = 2 * (d[:, 0] * eye[0] + d[:, 2] * eye[2])
        ts, _ = _quadratic(a, b, np.full(n, eye[0] ** 2 + eye[2] ** 2 - s * s))
        ys = eye[1] + ts * d[:, 1]
        side = np.where(np.abs(ys) <= s, ts, np.nan)
        caps = []
        for sign in (1.0, -1.0):
            with np.errstate(divide="ignore", invalid="ignore"):
                tc = (sign * s - eye[1]) / d[:, 1]
            p = eye + tc[:, None] * d
            on = (p[:, 0] ** 2 + p[:, 2] ** 2 <= s * s) & (d[:, 1] * sign < 0)
            caps.append(np.where(on, tc, np.nan))
        t = _first([side, *caps])
        p = eye + t[:, None] * d
        nside = np.stack([p[:, 0], np.zeros(n), p[:, 2]], -1) / s
        ncap = np.stack([np.zeros(n), np.sign(p[:, 1]), np.zeros(n)], -1)
        on_side = np.isclose(t, side, rtol=0, atol=1e-12)
        return t, np.where(on_side[:, None], nside, ncap)
    # torus, major radius 1, tube radius s: (|p|^2 + 1 - s^2)^2 = 4 (x^2 + z^2)
    t = np.full(n, np.nan)
    ee = eye @ eye
    k = ee + 1 - s * s
    for i in range(n):
        dv = d[i]
        de = dv @ eye
        coeffs = [
            1.0,
            4 * de,
            2 * k + 4 * de * de - 4 * (dv[0] ** 2 + dv[2] ** 2),
            4 * k * de - 8 * (eye[0] * dv[0] + eye[2] * dv[2]),
            k * k - 4 * (eye[0] ** 2 + eye[2] ** 2),
        ]
        r = np.roots(coeffs)
        r = r.real[(np.abs(r.imag) < 1e-7) & (r.real > 0)]
        if len(r):
            t[i] = r.min()
    p = eye + t[:, None] * d
    rho = np.hypot(p[:, 0], p[:, 2])
    ring = np.stack([p[:, 0] / rho, np.zeros(n), p[:, 2] / rho], -1)
    nv = p - ring
    return t, nv / np.linalg.norm(nv, axis=-1, keepdims=True)


def analytic_image(scene: Scene, shape: str, s: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(image (H, W, 4) uint8, mask) of the undisplaced shape under the lab shading of spec §2
    with a flat normal map: ambient + diffuse * max(0, N.L) times the albedo, plus Blinn's
    white specular where N.L > 0."""
    eye, dirs = pixel_rays(scene)
    d = dirs.reshape(-1, 3)
    t, nrm = analytic_hit(shape, eye, d, s)
    mask = np.isfinite(t)
    light = light_dir(scene)
    nl = nrm[mask] @ light
    hv = light - d[mask]
    hv /= np.linalg.norm(hv, axis=-1, keepdims=True)
    spec = scene.specular_strength * np.maximum(0.0, (nrm[mask] * hv).sum(-1)) ** scene.shininess
    albedo = np.array(ALBEDO) / 255.0
    c = albedo * (scene.ambient + scene.diffuse * np.maximum(0, nl))[:, None]
    c = c + np.where(nl > 0, spec, 0)[:, None]
    img = np.zeros((len(d), 4), np.uint8)
    img[:, 3] = 255
    img[mask, :3] = np.floor(np.clip(c, 0, 1) * 255 + 0.5)
    return img.reshape(scene.height, scene.width, 4), mask.reshape(scene.height, scene.width)


def constant(height: float, height_scale: float = 0.1):
    return make_material(
        np.full((16, 16), height, np.float32), color=ALBEDO, height_scale=height_scale
    )


# -- height 1: the analytic shape --------------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("mode", [0, 3])
def test_height_one_is_the_analytic_shape(hits_of, backend, shape, mode):
    scene = preview(shape, mode=mode)
    got = hits_of(backend, scene, constant(1.0))
    want, mask = analytic_image(scene, shape, 0.4 if shape == "torus" else 1.0)
    psnr = image_metrics(got.image, want).psnr
    assert psnr >= 45.0, f"{backend} {shape} mode {mode}: {psnr:.2f} dB vs the analytic shape"
    # the outline too: at most the pixels whose centre grazes the surface may differ
    assert int((got.mask != mask).sum()) <= 2


# -- height 0: the shape shrinks by height_scale * R --------------------------------------------
def _projected_radius(scene: Scene, r: float) -> float:
    """Radius in pixels of the outline of a sphere of radius r centred on the target."""
    cam = camera(scene)
    dist = float(np.linalg.norm(np.asarray(scene.eye) - np.asarray(scene.target)))
    return math.tan(math.asin(r / dist)) / cam.tan_half_fov * scene.height / 2


@pytest.mark.parametrize("backend", BACKENDS)
def test_height_zero_sphere_shrinks_by_height_scale_r(hits_of, backend):
    hs = 0.08
    scene = Scene(
        width=160, height=160, eye=(0.0, 0.0, 3.0), fov=50.0, shape="sphere", height_scale=hs
    )
    got = hits_of(backend, scene, constant(0.0, hs))
    inset = 1.0 - hs * REPEAT["sphere"](1.0)
    measured = math.sqrt(got.mask.sum() / math.pi)
    want = _projected_radius(scene, inset)
    assert abs(measured - want) < 0.5, (measured, want)
    assert abs(measured - _projected_radius(scene, 1.0)) > 5  # the shrink is visible


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("shape", ["cube", "cylinder", "torus"])
def test_height_zero_shape_is_its_inset(hits_of, backend, shape):
    hs = 0.08
    t = 2.0
    scene = preview(shape, height_scale=hs, tiling=t)
    got = hits_of(backend, scene, constant(0.0, hs))
    d = hs * REPEAT[shape](t)
    want_img, want = analytic_image(scene, shape, 0.4 - d if shape == "torus" else 1.0 - d)
    _, base = analytic_image(scene, shape, 0.4 if shape == "torus" else 1.0)
    differ = int((got.mask != want).sum())
    assert differ <= 3, f"{backend} {shape}: {differ} pixels off the inset's outline"
    assert int((base != want).sum()) > 40  # the inset is a different outline
    # inside, the inset is shaded as the analytic inset shape (flat normal map)
    assert image_metrics(got.image, want_img).psnr >= 35.0


# -- bricks: a bricked outline in mode 3, a circle in mode 2 ------------------------------------
def _outline_radii(mask: np.ndarray, centre: tuple[float, float], rays: int = 360) -> np.ndarray:
    """Per angle, the largest radius (pixels, 0.1 px steps) at which the mask is set."""
    cy, cx = centre
    ang = np.linspace(0, 2 * np.pi, rays, endpoint=False)
    rad = np.arange(0, min(mask.shape) / 2, 0.1)
    ys = np.round(cy + np.outer(np.sin(ang), rad) - 0.5).astype(int)
    xs = np.round(cx + np.outer(np.cos(ang), rad) - 0.5).astype(int)
    ok = (ys >= 0) & (ys < mask.shape[0]) & (xs >= 0) & (xs < mask.shape[1])
    inside = np.zeros(ys.shape, bool)
    inside[ok] = mask[ys[ok], xs[ok]]
    last = np.where(inside.any(1), inside.shape[1] - 1 - np.argmax(inside[:, ::-1], 1), 0)
    return rad[last]


@pytest.mark.parametrize("backend", BACKENDS)
def test_bricks_outline(hits_of, materials, backend):
    bricks = materials["bricks"]
    base = Scene(width=200, height=200, eye=(0.0, 0.0, 3.0), fov=45.0, shape="sphere")
    hs = 0.15  # deep mortar: height_scale * R = 0.47
    flat = hits_of(backend, base.replace(mode=2, height_scale=hs), bricks)
    deep = hits_of(backend, base.replace(mode=3, height_scale=hs), bricks)
    r_base = _projected_radius(base, 1.0)
    radii2 = _outline_radii(flat.mask, (100.0, 100.0))
    radii3 = _outline_radii(deep.mask, (100.0, 100.0))
    # mode 2: the base sphere, a circle
    assert np.abs(radii2 - r_base).max() < 1.0, np.abs(radii2 - r_base).max()
    # mode 3: bricks stand proud, mortar joints cut notches into the outline
    assert radii3.max() > r_base - 1.5
    assert np.ptp(radii3) > 3.0
    ring = r_base - 1.0  # just inside the base outline: bricks and background in turn
    ang = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    ys = np.round(100 + ring * np.sin(ang) - 0.5).astype(int)
    xs = np.round(100 + ring * np.cos(ang) - 0.5).astype(int)
    on = deep.mask[ys, xs]
    runs = int((on != np.roll(on, 1)).sum())
    assert runs >= 10, f"{backend}: the ring just inside the rim changes {runs} times"
    assert flat.mask[ys, xs].all()


# -- seams -------------------------------------------------------------------------------------
SEAM_VIEWS = {  # a camera in the x = 0 plane, behind (-z): the u seam is the image's centre line
    "sphere": dict(eye=(0.0, 0.6, -2.8)),
    "cylinder": dict(eye=(0.0, 0.8, -3.4)),
    "torus": dict(eye=(0.0, 1.2, -3.0)),
}


def _column_steps(img: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Mean |difference| between each pair of neighbouring columns, over rows where both hit."""
    a = img[..., :3].astype(np.float64)
    both = mask[:, 1:] & mask[:, :-1]
    diff = np.abs(a[:, 1:] - a[:, :-1]).mean(-1)
    with np.errstate(invalid="ignore"):
        return np.where(both, diff, 0).sum(0) / np.maximum(both.sum(0), 1)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("shape", sorted(SEAM_VIEWS))
def test_uv_seam_invisible(hits_of, materials, backend, shape):
    scene = Scene(width=120, height=90, shape=shape, tiling=2.0, **SEAM_VIEWS[shape])
    got = hits_of(backend, scene, materials["noise"])
    seam = scene.width // 2 - 1  # the step between columns W/2 - 1 and W/2
    # the rows where the centre line is the seam: u jumps there by whole repeats
    u = got.uv[..., 0]
    with np.errstate(invalid="ignore"):
        rows = np.abs(u[:, seam] - u[:, seam + 1]) > 1.0
    assert rows.sum() > 20
    steps = _column_steps(got.image[rows], got.mask[rows])
    near = np.r_[steps[seam - 12 : seam - 2], steps[seam + 3 : seam + 13]]
    assert steps[seam] <= 1.5 * np.median(near) + 1.0, (steps[seam], near)
    assert steps[seam] <= near.max()

"""`--background none` (docs/pbr.md "Output"): pixels whose rays miss the surface get alpha 0
(and colour 0) for compositing -- in the 8-bit image (PNG RGBA), the 16-bit PNG and the EXR's
A channel -- on the quad (with --silhouette) and on a shape, lab and pbr, Vulkan and reference
alike; without it every pixel keeps alpha 1."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from vkparallax import reference
from vkparallax.cli import main
from vkparallax.imageio.exr import read_exr
from vkparallax.output import display16
from vkparallax.scene import Scene, command_flags, resolve


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))


@pytest.mark.parametrize(
    "shape, shading", [("quad", "lab"), ("quad", "pbr"), ("sphere", "lab"), ("sphere", "pbr")]
)
def test_misses_are_transparent(renderer, materials, shape, shading):
    m = materials["bricks"]
    s = Scene(width=40, height=30, shape=shape, shading=shading, transparent=True)
    if shape != "quad":  # (the reference marches a shape exactly)
        s = s.replace(method="exact")
    else:
        s = s.replace(silhouette=True, eye=(0.0, 0.6, 2.2))
    for h in (renderer.render_hits(s, m, radiance=True), reference.render(s, m)):
        off = ~h.mask
        assert 50 < off.sum() < off.size
        assert np.array_equal(h.image[..., 3], np.where(h.mask, 255, 0))
        assert not h.image[off].any() and not h.radiance[off].any()
        assert np.all(h.radiance[h.mask, 3] == 1.0)
    opaque = renderer.render_hits(s.replace(transparent=False), m, radiance=True)
    assert np.all(opaque.image[..., 3] == 255) and np.all(opaque.radiance[..., 3] == 1.0)


def test_the_flag_writes_alpha_in_every_format(tmp_path):
    argv = ["render", "--size", "32x24", "--shape", "sphere", "--background", "none"]
    png, png16, exr = tmp_path / "a.png", tmp_path / "b.png", tmp_path / "c.exr"
    assert main([*argv, "-o", str(png)]) == 0
    assert main([*argv, "--bit-depth", "16", "-o", str(png16)]) == 0
    assert main([*argv, "--shading", "pbr", "-o", str(exr)]) == 0
    a8 = np.asarray(Image.open(png))
    assert a8.shape[-1] == 4 and set(np.unique(a8[..., 3])) == {0, 255}
    off = a8[..., 3] == 0
    assert png16.exists()  # (its alpha: display16, below)
    rad = read_exr(exr)
    assert rad.shape[-1] == 4 and np.array_equal(rad[..., 3] == 0, off)


def test_16_bit_alpha_follows_the_radiance():
    rad = np.ones((2, 3, 4), np.float32)
    rad[0, 1] = 0.0
    a = display16(rad, Scene())[..., 3]
    assert a[0, 1] == 0 and (a == 65535).sum() == 5


def test_the_flag_round_trips():
    s = resolve({"transparent": True})
    assert command_flags(s)[-2:] == ["--background", "none"]
    from vkparallax.cli import build_parser
    from vkparallax.cli.common import given_scene

    args = build_parser().parse_args(["render", "-o", "x.png", "--background", "none"])
    assert given_scene(args) == {"transparent": True}


def test_the_flag_words_in_a_manifest_and_a_keyframe_file(tmp_path):
    """`background = "none"` / `"environment"` in a manifest's [defaults] or a keyframe was
    refused ("expected three finite numbers X,Y,Z") though every command takes the flag's
    words; now they set the field the word sets, and a given --background still wins over
    the manifest's."""
    from vkparallax.animate.keyframes import load
    from vkparallax.errors import InputError
    from vkparallax.textures.manifest import manifest_defaults

    assert manifest_defaults({"background": "none"}, "m.toml") == {"transparent": True}
    assert manifest_defaults({"background": "environment"}, "m.toml") == {
        "background_environment": True
    }
    with pytest.raises(InputError, match="R,G,B .*, environment or none"):
        manifest_defaults({"background": "nonee"}, "m.toml")
    f = tmp_path / "m"
    f.mkdir()
    Image.fromarray(np.full((8, 8, 3), 200, np.uint8)).save(f / "c.png")
    (f / "material.toml").write_text(
        'color = "c.png"\n[defaults]\nbackground = "none"\nshape = "sphere"\n'
    )
    png, red = tmp_path / "a.png", tmp_path / "r.png"
    assert main(["render", "--material", str(f), "--size", "32x24", "-o", str(png)]) == 0
    assert np.asarray(Image.open(png))[0, 0].tolist() == [0, 0, 0, 0]
    argv = ["render", "--material", str(f), "--size", "32x24", "--background", "1,0,0"]
    assert main([*argv, "-o", str(red)]) == 0
    assert np.asarray(Image.open(red))[0, 0].tolist() == [255, 0, 0, 255]
    kf = tmp_path / "k.toml"
    kf.write_text(
        '[[keyframes]]\ntime = 0\nbackground = "none"\nshape = "sphere"\n[[keyframes]]\ntime = 1\n'
    )
    keys = load(kf).keys
    assert keys[0].values == {"transparent": True, "shape": "sphere"}


def test_webp_and_avif_keep_the_alpha_exactly(tmp_path):
    """What docs/pbr.md says of the lossy alpha outputs: the alpha is the PNG's, exactly
    (their colour under alpha 0 is the encoder's: not checked, not promised)."""
    from PIL import features

    argv = ["render", "--size", "32x24", "--shape", "sphere", "--background", "none", "-q"]
    assert main([*argv, "-o", str(tmp_path / "a.png")]) == 0
    want = np.asarray(Image.open(tmp_path / "a.png"))[..., 3]
    outs = [".webp"] + ([".avif"] if features.check("avif") else [])
    for ext in outs:
        assert main([*argv, "-o", str(tmp_path / f"a{ext}")]) == 0
        got = np.asarray(Image.open(tmp_path / f"a{ext}").convert("RGBA"))[..., 3]
        assert np.array_equal(got, want), ext

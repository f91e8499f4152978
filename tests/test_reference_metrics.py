"""Image and hit metrics on hand-made inputs, diff images, and `vkparallax compare`."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

from vkparallax.cli import main
from vkparallax.errors import UsageError
from vkparallax.hits import Hits
from vkparallax.reference import (
    hit_metrics,
    image_metrics,
    render,
    texture_lod,
    write_diff_image,
)
from vkparallax.reference.exact import first_crossing
from vkparallax.reference.metrics import wrong_layer
from vkparallax.reference.synthetic import make_material
from vkparallax.scene import Scene


def _img(h=20, w=30, value=100):
    a = np.full((h, w, 4), value, np.uint8)
    a[..., 3] = 255
    return a


def test_image_metrics_identical_and_known_difference():
    a = _img()
    m = image_metrics(a, a.copy())
    assert m.psnr == math.inf and m.max_abs == 0 and m.mean_abs == 0 and m.share_over == 0
    b = a.copy()
    b[3, 4, 1] += 20  # one channel of one pixel
    b[5, 6, :3] += 5  # below the threshold
    m = image_metrics(a, b, threshold=8)
    mse = (20**2 + 3 * 5**2) / (20 * 30 * 4)  # R, G, B and alpha
    assert m.psnr == pytest.approx(10 * math.log10(255**2 / mse))
    assert m.max_abs == 20
    assert m.mean_abs == pytest.approx((20 + 15) / (20 * 30 * 4))
    assert m.share_over == pytest.approx(1 / 600)
    assert image_metrics(a, b, threshold=4).share_over == pytest.approx(2 / 600)
    b[..., 3] = 200  # alpha is compared too
    assert image_metrics(a, b).max_abs == 55 and image_metrics(a, b).share_over == 1.0
    assert image_metrics(a[..., :3], a).psnr == math.inf  # no alpha = opaque


def test_image_metrics_size_mismatch_is_a_usage_error():
    with pytest.raises(UsageError, match="differ in size"):
        image_metrics(_img(20, 30), _img(30, 20))


def test_write_diff_image_magnifies_and_panels(tmp_path):
    a, b = _img(), _img()
    b[2, 3, 0] = 110
    out = write_diff_image(a, b, tmp_path / "d.png", magnify=10)
    d = np.asarray(Image.open(out))
    assert d.shape == (20, 30, 4)
    assert tuple(d[2, 3]) == (100, 0, 0, 255) and d[..., :3].sum() == 100
    p = np.asarray(Image.open(write_diff_image(a, b, tmp_path / "p.png", 10, panels=True)))
    assert p.shape == (20, 90, 4)
    np.testing.assert_array_equal(p[:, 30:60], b)
    assert sorted(x.name for x in tmp_path.iterdir()) == ["d.png", "p.png"]  # no temp files


def _hits(uv, depth):
    uv = np.asarray(uv, np.float32)
    mask = np.isfinite(uv).all(-1)
    return Hits(image=_img(*uv.shape[:2]), uv=uv, depth=np.asarray(depth, np.float32), mask=mask)


def test_hit_metrics_uv_error_in_height_texels():
    m = make_material(np.ones((32, 64)))  # W = 64, H = 32
    uv = np.full((4, 5, 2), 0.5)
    exact = _hits(uv, np.zeros((4, 5)))
    moved = uv.copy()
    moved[..., 0] += 2 / 64  # two texels along u
    moved[0, 0, 1] += 3 / 32  # one pixel: 3 more along v -> sqrt(13)
    moved[1, 1] = np.nan  # a miss: not counted
    hm = hit_metrics(_hits(moved, np.zeros((4, 5))), exact, m)
    assert hm.pixels == 19
    assert hm.uv_err_max == pytest.approx(math.sqrt(13), rel=1e-5)
    assert hm.uv_err_mean == pytest.approx((18 * 2 + math.sqrt(13)) / 19, rel=1e-5)
    assert hm.wrong_layer_share == 0 and hm.psnr == math.inf
    where = np.zeros((4, 5), bool)
    where[0, 0] = True
    assert hit_metrics(_hits(moved, np.zeros((4, 5))), exact, m, where=where).pixels == 1


def test_wrong_layer_needs_air_between_the_hits():
    # Floor at h = 0.5 with a raised strip (h = 1) on texel columns 16..31. A ray moving +u
    # from u = 10/64 at 8 uv per unit depth enters the strip's near wall, runs inside it, leaves
    # it into the air past its far wall (u ~ 0.5, depth ~0.044 < the floor's 0.05) and meets
    # the floor at u ~ 0.55. A method hit on that floor is on another layer; one further inside
    # the strip is not; one short of the exact hit never is.
    n = 64
    h = np.full((n, n), 0.5)
    h[:, 16:32] = 1.0
    hs = 0.1
    m = make_material(h, height_scale=hs)
    uv0 = np.array([[10 / 64, 0.5]])
    step = np.array([[8.0, 0.0]])
    heights = m.texture_levels()["height"].as_float(0)[..., 0]
    de = first_crossing(heights, uv0, step, np.zeros(1), np.full(1, hs), hs)[0][0]
    assert 15 / 64 < uv0[0, 0] + 8 * de < 16.5 / 64  # on the near wall

    def at(d):
        return [uv0[0, 0] + 8 * d, 0.5]

    d_floor = (1 - heights[0, 0]) * hs
    exact = _hits([[at(de)] * 3], [[de] * 3])
    got = _hits([[at(d_floor), at(0.03), at(de - 0.004)]], [[d_floor, 0.03, de - 0.004]])
    assert wrong_layer(got, exact, m).tolist() == [[True, False, False]]
    assert hit_metrics(got, exact, m).wrong_layer_share == pytest.approx(1 / 3)


def test_texture_lod_marks_level_zero_pixels():
    m = make_material(np.ones((32, 32)))
    lod = texture_lod(Scene(width=200, height=150), m)
    hits = render(Scene(width=200, height=150), m)
    assert np.isfinite(lod[hits.mask]).all() and np.isnan(lod[~hits.mask]).all()
    assert (lod[hits.mask] <= 0).all()
    lod = texture_lod(Scene(width=40, height=30), m)
    assert (lod[np.isfinite(lod)] > 0).any()


def _save(path, a):
    Image.fromarray(a, "RGBA").save(path)
    return str(path)


def test_compare_cli_prints_metrics_and_writes_diff(tmp_path, capsys):
    a, b = _img(), _img()
    b[0, 0, :3] = 200
    pa, pb = _save(tmp_path / "a.png", a), _save(tmp_path / "b.png", b)
    diff = tmp_path / "diff.png"
    rc = main(["compare", pa, pb, "--diff", str(diff), "--threshold", "50", "--magnify", "2"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "PSNR" in out and "max abs    100" in out and "over 50" in out and "(1)" in out
    d = np.asarray(Image.open(diff))
    assert tuple(d[0, 0]) == (200, 200, 200, 255)
    assert main(["compare", pa, pa]) == 0
    assert "PSNR       inf dB" in capsys.readouterr().out


def test_compare_cli_errors_are_one_line(tmp_path, capsys):
    pa = _save(tmp_path / "a.png", _img(20, 30))
    pb = _save(tmp_path / "b.png", _img(30, 20))
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not a png")
    cases = [
        ([pa, pb], 2, "expected images of the same size"),
        ([pa, str(tmp_path / "missing.png")], 1, "no such file"),
        ([pa, str(junk)], 1, "cannot read"),
        ([pa, pa, "--threshold", "300"], 2, "0..255"),
        ([pa, pa, "--diff", str(tmp_path / "nodir" / "d.png")], 2, "does not exist"),
    ]
    for argv, code, text in cases:
        assert main(["compare", *argv]) == code
        err = capsys.readouterr().err
        assert text in err and err.count("\n") == 1 and "Traceback" not in err

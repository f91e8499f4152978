"""Native memory stays flat over many frames that alternate every pipeline variant, size,
material and method (Mesa 22.3's lavapipe recompiled and leaked the shader at every submit for
modes 0 and 1 while the parameters were a uniform buffer: ~220 MB per 1000 such frames;
glsl/params.glsl, docs/performance.md)."""

from __future__ import annotations

from vkparallax.soak import cycle, soak


def test_the_cycle_covers_every_mode_method_and_variant():
    scenes = cycle(["bricks", "cobbles"])
    assert {s.mode for s, _ in scenes} == {0, 1, 2, 3}
    assert len({(s.mode, s.method, s.shadows, s.specular, s.silhouette) for s, _ in scenes}) > 50
    assert {m for _, m in scenes} == {"bricks", "cobbles"}
    assert len({(s.width, s.height) for s, _ in scenes}) == 3


def test_rss_flat_over_600_alternating_frames(renderer):
    r = soak(600, renderer=renderer, every=100)
    # with the leak: ~70 MB here (300 frames of modes 0/1)
    assert r.growth_mb < 6.0, f"RSS grew {r.growth_mb:.1f} MB after warm-up: {r.samples}"

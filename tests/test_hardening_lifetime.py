"""A Renderer's and a Material's lifetime as a hostile caller uses them: every use after
close() is one ClosedError (it used to abort the process in vkQueueSubmit), a Material's
arrays cannot change under an upload (it used to render the stale upload silently), and two
threads sharing one Renderer serialise (it used to fail "slot 0 still has a frame in
flight")."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import threading

import numpy as np
import pytest
from synthetic import raised_block

from vkparallax import Scene
from vkparallax.errors import ClosedError, VkParallaxError

SMALL = Scene(width=40, height=30)

_AFTER_CLOSE = textwrap.dedent(
    """
    import sys
    sys.path.insert(0, "tests")
    from synthetic import raised_block
    from vkparallax import Scene
    from vkparallax.render import Renderer
    s, m = Scene(width=32, height=24), raised_block(16, 4, 12)
    r = Renderer()
    r.render(s, m)
    r.close()
    uses = {
        "render": lambda: r.render(s, m),
        "render_view": lambda: r.render_view(s, m),
        "render_hits": lambda: r.render_hits(s, m),
        "frames": lambda: list(r.frames([s, s, s], m)),
        "prepare": lambda: r.prepare(s, m),
        "gpu_time_ms": lambda: r.gpu_time_ms(),
        "gpu_times_ms": lambda: r.gpu_times_ms(1),
    }
    for name, use in uses.items():
        try:
            use()
        except Exception as e:
            print(name, type(e).__name__, e)
        else:
            print(name, "no error")
    """
)


def test_every_use_after_close_is_one_closed_error():
    p = subprocess.run(
        [sys.executable, "-c", _AFTER_CLOSE], capture_output=True, text=True, timeout=120
    )
    assert p.returncode == 0, (p.returncode, p.stderr[-2000:])
    lines = p.stdout.strip().splitlines()
    assert len(lines) == 7, p.stdout
    for line in lines:
        name, kind, *msg = line.split()
        assert kind == "ClosedError" and "Renderer is closed" in line, line


def test_closed_error_is_a_vkparallax_error():
    from vkparallax.render import Renderer

    r = Renderer()
    r.close()
    with pytest.raises(ClosedError, match="Renderer is closed") as e:
        r.render(SMALL, raised_block(16, 4, 12))
    assert isinstance(e.value, VkParallaxError) and "\n" not in str(e.value)


def test_closing_inside_a_frames_iteration_stops_it_cleanly():
    from vkparallax.render import Renderer

    r = Renderer()
    it = r.frames([SMALL] * 6, raised_block(16, 4, 12))
    next(it)
    r.close()
    with pytest.raises(ClosedError):
        list(it)


def test_a_materials_arrays_are_frozen(renderer):
    m = raised_block(16, 4, 12)
    first = renderer.render(SMALL, m)
    with pytest.raises(ValueError, match="read-only"):
        m.color[...] = 0
    with pytest.raises(ValueError, match="read-only"):
        m.height[...] = 0.5
    with pytest.raises(ValueError, match="read-only"):
        m.normal[..., 0] = 1.0
    assert np.array_equal(renderer.render(SMALL, m), first)


def test_a_view_given_to_a_material_is_copied(renderer):
    from vkparallax.textures import Material

    base = raised_block(16, 4, 12)
    color = np.array(base.color)  # a writeable array the caller keeps
    m = Material("view", color[:, :], base.normal, base.height, height_scale=0.1)
    first = renderer.render(SMALL, m)
    color[...] = 0  # the caller's own memory: the Material does not see it
    assert np.array_equal(renderer.render(SMALL, m), first)
    assert m.color.any()


def test_assigning_a_map_uploads_it(renderer):
    from vkparallax.textures import Material

    m = raised_block(16, 4, 12)
    first = renderer.render(SMALL, m)
    black = np.zeros_like(m.color)
    black[..., 3] = 255
    m.color = black
    fresh = Material("black", black, m.normal, m.height, height_scale=0.1)
    again = renderer.render(SMALL, m)
    assert not np.array_equal(again, first)
    assert np.array_equal(again, renderer.render(SMALL, fresh))


def test_two_threads_on_one_renderer_serialise(renderer):
    m = raised_block(16, 4, 12)
    scenes = [Scene(width=24 + 4 * k, height=18 + 2 * k, mode=k % 4) for k in range(6)]
    want = [renderer.render(s, m) for s in scenes]
    got: dict[int, list] = {0: [], 1: []}
    errors: list[BaseException] = []
    start = threading.Barrier(2)

    def work(t: int) -> None:
        start.wait()
        try:
            for _ in range(5):
                got[t].append([renderer.render(s, m) for s in scenes])
                got[t].append(list(renderer.frames(scenes, m)))
        except BaseException as e:  # noqa: BLE001 -- reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(t,)) for t in (0, 1)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    assert not errors, errors[0]
    for t in (0, 1):
        assert len(got[t]) == 10
        for run in got[t]:
            assert all(np.array_equal(a, b) for a, b in zip(run, want, strict=True))

"""The device a command line opens on a thread while it imports (vk/early.py): handed to the
Renderer when the parsed arguments are the ones it was started with, closed otherwise or at
exit; its error is the one the Renderer's own open raises; the command line starts it only
where a command will open a device."""

from __future__ import annotations

import subprocess
import sys

import pytest

from vkparallax.cli import _flag, _open_early
from vkparallax.errors import UsageError
from vkparallax.render import Renderer
from vkparallax.scene import Scene
from vkparallax.vk import early
from vkparallax.vk.context import Context, validation_requested


@pytest.fixture(autouse=True)
def _none_left():
    yield
    left = early.take("-", None)  # (nothing may stay pending into the next test)
    assert left is None


def test_the_renderer_takes_the_early_device(materials):
    early.start("auto", None)
    pending = early._early
    with Renderer("auto") as r:
        assert r.ctx is pending.ctx and not r.ctx.closed
        img = r.render(Scene(width=32, height=24), materials["bricks"])
    assert img.shape == (24, 32, 4) and pending.ctx.closed
    with Renderer("auto") as r:  # only once: the next one opens its own
        assert r.ctx is not pending.ctx


@pytest.mark.parametrize(
    "args",
    [("cpu", None, (), ()), ("auto", not validation_requested(), (), ()),
     ("auto", None, ("VK_KHR_surface",), ())],
    ids=["another device", "another validation", "extensions"],
)  # fmt: skip
def test_other_arguments_close_it(args):
    early.start("auto", None)
    pending = early._early
    assert early.take(*args) is None
    assert pending.ctx is not None and pending.ctx.closed


def test_its_error_is_the_open_s_error():
    with pytest.raises(UsageError) as own:
        Context("99")
    early.start("99", None)
    with pytest.raises(UsageError) as got:
        early.take("99", None)
    assert str(got.value) == str(own.value)


def test_one_never_taken_is_closed_at_exit():
    code = "from vkparallax.vk import early; early.start('auto', None); print('ok')"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout == "ok\n" and r.stderr == "", r.stderr


def test_the_flags_are_read_as_argparse_reads_them():
    argv = ["render", "--device", "cpu", "--size", "8x8", "--device=gpu", "-o", "x.png"]
    assert _flag(argv, "--device", "auto") == "gpu"
    assert _flag(["render"], "--device", "auto") == "auto"
    assert _flag(["render", "--device"], "--device", "auto") == "auto"


@pytest.mark.parametrize(
    "argv, started",
    [
        (["render", "-o", "x.png"], True),
        (["render", "--backend", "reference", "-o", "x.png"], False),
        (["render", "--help"], False),
        (["preview", "-o", "x.png"], False),
    ],
)
def test_the_command_line_starts_it_only_where_a_device_opens(argv, started):
    _open_early(argv[0], argv)
    pending = early._early
    assert (pending is not None) == started
    if pending is not None:
        assert pending.key == ("auto", validation_requested())
        early.take("-", None)  # (closed)
        assert pending.ctx.closed

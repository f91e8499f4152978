"""The device really is what CI expects, and the validation layer is really on."""

from __future__ import annotations

import os

from conftest import validation_on

from vkparallax.cli import main


def test_device_is_expected(renderer):
    # `make test` sets VKPARALLAX_EXPECT_DEVICE=llvmpipe: CI must run on lavapipe, not on
    # whatever else happens to be installed.
    want = os.environ.get("VKPARALLAX_EXPECT_DEVICE", "llvmpipe")
    assert want.lower() in renderer.device_name.lower(), renderer.device_name
    if want == "llvmpipe":
        assert renderer.ctx.info.type == "cpu"


def test_validation_layer_is_on_under_make_test(renderer):
    assert renderer.ctx.validate == validation_on()
    if validation_on():
        from vkparallax.vk.context import VALIDATION_LAYER

        vk = renderer.ctx.vk
        layers = [p.layerName for p in vk.vkEnumerateInstanceLayerProperties()]
        assert VALIDATION_LAYER in layers


def test_validation_errors_are_caught():
    """A deliberate misuse reaches our messenger as an error (so the autouse fixture works)."""
    from vkparallax.vk.context import Context

    with Context(validate=True) as ctx:
        vk = ctx.vk
        try:  # size 0 is invalid usage (VUID-VkBufferCreateInfo-size-00912)
            buf = vk.vkCreateBuffer(
                ctx.device,
                vk.VkBufferCreateInfo(
                    size=0,
                    usage=vk.VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT,
                    sharingMode=vk.VK_SHARING_MODE_EXCLUSIVE,
                ),
                None,
            )
            vk.vkDestroyBuffer(ctx.device, buf, None)
        except vk.VkException:
            pass
        errors = [m for s, m in ctx.messages if s == "error"]
        ctx.messages.clear()
    assert errors and "size" in errors[0]
    # keep the session log clean: this error was wanted
    from vkparallax.vk import context as c

    c.VALIDATION_LOG[:] = [(s, m) for s, m in c.VALIDATION_LOG if m not in errors]


def test_devices_command(capsys):
    assert main(["devices"]) == 0
    out = capsys.readouterr().out
    assert "auto ->" in out and "llvmpipe" in out.lower()

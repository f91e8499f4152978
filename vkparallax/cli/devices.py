"""`vkparallax devices`: the Vulkan devices seen, which one `auto` picks, and why."""

from __future__ import annotations

import argparse

from ..errors import DeviceError

NAME = "devices"
HELP = "list the Vulkan devices and say which one --device auto picks"
OUTPUT = "Output: the list goes to stdout; no device at all is an error (stderr, exit 1)."


def add_arguments(p: argparse.ArgumentParser) -> None:
    pass


def run(args: argparse.Namespace) -> int:
    from ..vk.context import list_devices

    infos, best, why = list_devices()
    if not infos:
        raise DeviceError(why)
    for d in infos:
        mark = "*" if best is not None and d.index == best.index else " "
        ts = f"timestamps {d.timestamp_period:g} ns" if d.timestamps else "no timestamps"
        print(
            f"{mark} {d.index}: {d.name}  [{d.type}, Vulkan {d.api_version}, "
            f"vendor {d.vendor_id:#06x}, {ts}, max image {d.max_image_dim}]"
        )
    assert best is not None  # list_devices picks one whenever it found any
    print(f"auto -> {best.index}: {best.name} ({why})")
    return 0

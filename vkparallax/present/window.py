"""The GLFW window of `vkparallax view`: no OpenGL context (CLIENT_API = NO_API), a Vulkan
surface, and its input turned into plain events for `Controls`.

GLFW callbacks only append to `events`; the main loop drains them in order, so a key that
changes the scene and a later `P` are seen in the order they were pressed."""

from __future__ import annotations

import os
import time
from collections import deque
from types import ModuleType
from typing import TYPE_CHECKING

from ..errors import DeviceError

if TYPE_CHECKING:
    from ..vk.context import Context
    from ..vk.handles import Handle

NO_DISPLAY_HINT = (
    "use `vkparallax render -o OUT.png` for an image without a window, "
    "or run under a virtual display: `xvfb-run -s '-screen 0 1280x720x24' vkparallax view ...`"
)


def _import_glfw() -> ModuleType:
    try:
        import glfw
    except ImportError as e:  # the package is there but no GLFW shared library was found
        raise DeviceError(
            f"cannot load GLFW ({e}): install the `glfw` wheel (it bundles the library) "
            "or `apt-get install libglfw3`"
        ) from None
    return glfw


def _init_with_retries(glfw: ModuleType, tries: int = 5) -> bool:
    """glfw.init(), retried: an X server (Xvfb seen) sometimes drops a new connection at once
    when another client just left, and XOpenDisplay then fails although the display is up."""
    for i in range(tries):
        if glfw.init():
            return True
        time.sleep(0.05 * (i + 1))
    return False


class Window:
    """A resizable GLFW window with no client API; `events` collects input in order:

    ("key", name, action, mods)   action: "press" | "repeat"; name like "1", "LEFT", "Q"
    ("button", name, pressed, mods, x, y)   name: "left" | "right" | "middle"
    ("cursor", x, y)   ("scroll", dy)
    """

    def __init__(self, width: int, height: int, title: str = "vkparallax view") -> None:
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise DeviceError(
                f"`vkparallax view` needs a display and none is set; {NO_DISPLAY_HINT}"
            )
        self.glfw = glfw = _import_glfw()
        self._errors: list[str] = []
        self._error_cb = lambda code, text: self._errors.append(
            text.decode("utf-8", "replace") if isinstance(text, bytes) else str(text)
        )
        glfw.set_error_callback(self._error_cb)
        if not _init_with_retries(glfw):
            raise DeviceError(
                f"cannot open the display {os.environ.get('DISPLAY', '')!r} "
                f"({self._last_error()}); {NO_DISPLAY_HINT}"
            )
        self._initialised = True
        self.window = None
        try:
            if not glfw.vulkan_supported():
                raise DeviceError(
                    "GLFW finds no Vulkan loader for windows: install libvulkan1 and a driver "
                    "(mesa-vulkan-drivers)"
                )
            glfw.window_hint(glfw.CLIENT_API, glfw.NO_API)
            glfw.window_hint(glfw.RESIZABLE, glfw.TRUE)
            self.window = glfw.create_window(width, height, title, None, None)
            if not self.window:
                raise DeviceError(f"cannot create a {width}x{height} window ({self._last_error()})")
        except BaseException:
            self.close()
            raise
        self.events: deque[tuple] = deque()
        self.resized = False
        self._cursor: tuple[float, float] | None = None
        self._keys = {
            getattr(glfw, n): n[4:] for n in dir(glfw) if n.startswith("KEY_") and n != "KEY_LAST"
        }
        self._buttons = {
            glfw.MOUSE_BUTTON_LEFT: "left",
            glfw.MOUSE_BUTTON_RIGHT: "right",
            glfw.MOUSE_BUTTON_MIDDLE: "middle",
        }
        # Keep the callables referenced: GLFW holds only C pointers to them.
        self._callbacks = (
            glfw.set_key_callback(self.window, self._on_key),
            glfw.set_mouse_button_callback(self.window, self._on_button),
            glfw.set_cursor_pos_callback(self.window, self._on_cursor),
            glfw.set_scroll_callback(self.window, self._on_scroll),
            glfw.set_framebuffer_size_callback(self.window, self._on_resize),
        )

    def _last_error(self) -> str:
        return self._errors[-1] if self._errors else "no reason given"

    # -- callbacks (they only record) ----------------------------------------------------------
    def _on_key(self, _w: object, key: int, _scancode: int, action: int, mods: int) -> None:
        glfw = self.glfw
        if action == glfw.RELEASE:
            return
        name = self._keys.get(key)
        if name is not None:
            self.events.append(("key", name, "repeat" if action == glfw.REPEAT else "press", mods))

    def _on_button(self, _w: object, button: int, action: int, mods: int) -> None:
        # Where the pointer was when the button went down: the last motion event, not the
        # pointer now (events can be handled in a batch, after the pointer moved on).
        if self._cursor is None:
            self._cursor = self.glfw.get_cursor_pos(self.window)
        x, y = self._cursor
        name = self._buttons.get(button)
        if name is not None:
            self.events.append(("button", name, action == self.glfw.PRESS, mods, x, y))

    def _on_cursor(self, _w: object, x: float, y: float) -> None:
        self._cursor = (x, y)
        self.events.append(("cursor", x, y))

    def _on_scroll(self, _w: object, _dx: float, dy: float) -> None:
        self.events.append(("scroll", dy))

    def _on_resize(self, _w: object, _width: int, _height: int) -> None:
        self.resized = True

    # -- queries -------------------------------------------------------------------------------
    @staticmethod
    def required_instance_extensions() -> tuple[str, ...]:
        """The instance extensions a Vulkan surface for a window needs (after init)."""
        glfw = _import_glfw()
        return tuple(glfw.get_required_instance_extensions() or ())

    def shift_down(self, mods: int) -> bool:
        return bool(mods & self.glfw.MOD_SHIFT)

    def framebuffer_size(self) -> tuple[int, int]:
        """Pixels of the drawable area: (0, 0) while minimised."""
        w, h = self.glfw.get_framebuffer_size(self.window)
        return int(w), int(h)

    def should_close(self) -> bool:
        return bool(self.glfw.window_should_close(self.window))

    def request_close(self) -> None:
        self.glfw.set_window_should_close(self.window, True)

    def poll(self) -> None:
        self.glfw.poll_events()

    def wait(self, timeout_s: float) -> None:
        """Sleep until an event comes or timeout_s passes (used while minimised)."""
        self.glfw.wait_events_timeout(timeout_s)

    def set_title(self, title: str) -> None:
        self.glfw.set_window_title(self.window, title)

    # -- Vulkan --------------------------------------------------------------------------------
    def create_surface(self, ctx: Context) -> Handle:
        """A VkSurfaceKHR for this window, owned by `ctx` (destroyed before the instance)."""
        vk = ctx.vk
        p = vk.ffi.new("VkSurfaceKHR*")
        res = self.glfw.create_window_surface(ctx.instance, self.window, None, p)
        if res != vk.VK_SUCCESS:
            raise DeviceError(
                f"glfwCreateWindowSurface failed (VkResult {res}, {self._last_error()}): the "
                f"device {ctx.info.name} cannot present to this display"
            )
        surface = p[0]
        destroy = vk.vkGetInstanceProcAddr(ctx.instance, "vkDestroySurfaceKHR")
        instance = ctx.instance
        ctx.own(lambda: destroy(instance, surface, None))
        return surface

    # -- lifetime ------------------------------------------------------------------------------
    def close(self) -> None:
        """Destroy the window and terminate GLFW (idempotent). Call after the Vulkan objects
        that use its surface are gone."""
        glfw = getattr(self, "glfw", None)
        if glfw is None or not getattr(self, "_initialised", False):
            return
        if self.window:
            glfw.destroy_window(self.window)
            self.window = None
        glfw.terminate()
        self._initialised = False

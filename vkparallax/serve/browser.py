"""Headless Chromium driving the page (the browser tests and tools/figures/serve_latency.py): the
system's chromium and chromedriver (Debian `chromium chromium-driver`, `make setup` installs
them) through Selenium (`pip install vkparallax[dev]`), started so that it sends nothing off
this machine: no Selenium Manager download (explicit Service path, SE_OFFLINE), no
background networking, component updates, sync or first-run, and every host name but
127.0.0.1 resolving to nothing.

Also the page-side helpers: the canvas pixels, waiting for a frame, the downloaded PNG."""

from __future__ import annotations

import base64
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from typing import Any

import numpy as np

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
FLAGS = (
    "--headless=new",
    "--no-sandbox",  # needed as root (the chromedriver log says so)
    "--disable-gpu",
    "--disable-dev-shm-usage",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--no-default-browser-check",
    # every name resolves to nothing but 127.0.0.1 and localhost (Chromium answers that itself)
    "--host-resolver-rules=MAP * ~NOTFOUND , EXCLUDE 127.0.0.1 , EXCLUDE localhost",
)


def available() -> str | None:
    """None when Chromium, its driver and Selenium are here, else what is missing."""
    for path in (CHROMIUM, CHROMEDRIVER):
        if not shutil.which(path):
            return f"{path} (apt-get install chromium chromium-driver)"
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium (pip install vkparallax[dev])"
    return None


class Browser:
    """One headless Chromium with a fresh profile; a context manager (`quit` removes the
    profile). `driver` is the Selenium WebDriver."""

    def __init__(self, width: int = 1280, height: int = 900) -> None:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service

        os.environ.setdefault("SE_OFFLINE", "true")
        self.profile = tempfile.mkdtemp(prefix="vkparallax-chromium-")
        opts = webdriver.ChromeOptions()
        opts.binary_location = CHROMIUM
        for f in FLAGS:
            opts.add_argument(f)
        opts.add_argument(f"--user-data-dir={self.profile}")
        opts.add_argument(f"--window-size={width},{height}")
        try:
            self.driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
        except BaseException:
            shutil.rmtree(self.profile, ignore_errors=True)
            raise
        self.driver.set_script_timeout(60)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc: object) -> None:
        self.quit()

    def quit(self) -> None:
        try:
            self.driver.quit()
        finally:
            shutil.rmtree(self.profile, ignore_errors=True)

    # -- the page ----------------------------------------------------------------------------
    def open(self, url: str, timeout: float = 60) -> dict:
        """Load the page and wait for its first settled frame; that frame's header."""
        self.driver.get(url)
        return self.wait_frame(lambda h: h["settled"], timeout)

    def js(self, script: str, *args: object) -> Any:  # what the script returns, as JSON
        return self.driver.execute_script(script, *args)

    def last(self) -> dict | None:
        """The header of the last frame the page drew (None before the first)."""
        return self.js("return window.vkp ? window.vkp.last : null")

    def wait_frame(self, pred: Callable[[dict], bool], timeout: float = 60) -> dict:
        """Wait until the last drawn frame's header satisfies pred(header)."""
        deadline = time.monotonic() + timeout
        while True:
            h = self.last()
            if h is not None and pred(h):
                return h
            if time.monotonic() > deadline:
                errors = self.js("return window.vkp ? window.vkp.errors : null")
                raise TimeoutError(f"no such frame in {timeout} s; last {h}, errors {errors}")
            time.sleep(0.02)

    def canvas(self) -> np.ndarray:
        """The canvas pixels, (H, W, 4) uint8, as getImageData gives them."""
        b64 = self.js(
            """
            const c = document.getElementById('frame');
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
            let s = '';
            for (let i = 0; i < d.length; i += 0x8000)
              s += String.fromCharCode.apply(null, d.subarray(i, i + 0x8000));
            return [c.width, c.height, btoa(s)];
            """
        )
        w, h, data = b64
        return np.frombuffer(base64.b64decode(data), np.uint8).reshape(h, w, 4).copy()

    def download(self, timeout: float = 60) -> bytes:
        """Click Download PNG and return the bytes of the file the page saved."""
        self.js("window.vkp.lastDownload = null")
        self.driver.find_element("id", "download").click()
        deadline = time.monotonic() + timeout
        while not self.js("return window.vkp.lastDownload !== null"):
            if time.monotonic() > deadline:
                raise TimeoutError("no download")
            time.sleep(0.02)
        data = self.driver.execute_async_script(
            """
            const done = arguments[arguments.length - 1];
            const r = new FileReader();
            r.onload = () => done(r.result.split(',')[1]);
            r.readAsDataURL(window.vkp.lastDownload);
            """
        )
        return base64.b64decode(data)

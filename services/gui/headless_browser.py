"""Headless Chromium on the GUI (Debian `chromium` + `chromium-driver`, selenium).

The browser test drives it, and `pleura bench study` keeps the GUI open in it while it
counts the live follower's misses: a browser drawing the scene is part of the load the
GUI puts on the machine (its websocket stream and the software-rendered WebGL).
"""

from __future__ import annotations

import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")


def available() -> str | None:
    """None when headless Chromium can run, else why not."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install -e '.[dev]')"
    if CHROMIUM is None or DRIVER is None:
        return "chromium / chromedriver not installed (make system-deps as root)"
    return None


def headless_chromium(width: int = 1100, height: int = 800):
    """A fresh headless Chromium: no sandbox, no GPU, no background networking."""
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    profile = Path(tempfile.mkdtemp(prefix="pleura-chromium-"))
    options = Options()
    options.binary_location = CHROMIUM
    for flag in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-default-apps",
        "--disable-sync",
        "--no-first-run",
        "--disable-dev-shm-usage",
        f"--window-size={width},{height}",
        f"--user-data-dir={profile}",
    ):
        options.add_argument(flag)
    try:
        driver = webdriver.Chrome(options=options, service=Service(DRIVER))
    except Exception:
        shutil.rmtree(profile, ignore_errors=True)
        raise
    driver.set_page_load_timeout(90)
    driver.set_script_timeout(60)
    return driver, profile


def page_text(driver) -> str:
    """The page's text. `textContent`, not `innerText`: innerText forces a layout that waits
    for the software-rendered WebGL canvas and can stall the renderer for tens of seconds."""
    return driver.execute_script("return document.getElementById('root').textContent") or ""


@contextmanager
def gui_in_chromium(
    url: str, ready: Callable[[str], bool], timeout_s: float = 150.0
) -> Iterator[object]:
    """The GUI at `url` open in headless Chromium until the block ends, once `ready(page
    text)` holds; raises TimeoutError (browser closed) when it does not within `timeout_s`."""
    driver, profile = headless_chromium()
    try:
        driver.get(url)
        deadline = time.monotonic() + timeout_s
        while not ready(page_text(driver)):
            if time.monotonic() > deadline:
                raise TimeoutError(f"the GUI at {url} did not show its live panels")
            time.sleep(1.0)
        yield driver
    finally:
        try:
            driver.quit()
        finally:
            shutil.rmtree(profile, ignore_errors=True)

"""Headless Chromium for the GUI tests (Debian `chromium` + `chromium-driver`, selenium)."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")


def available() -> str | None:
    """None when a browser test can run, else why not."""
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
    driver = webdriver.Chrome(options=options, service=Service(DRIVER))
    driver.set_page_load_timeout(90)
    driver.set_script_timeout(60)
    return driver, profile


def page_text(driver) -> str:
    """The page's text. `textContent`, not `innerText`: innerText forces a layout that waits
    for the software-rendered WebGL canvas and can stall the renderer for tens of seconds."""
    return driver.execute_script("return document.getElementById('root').textContent") or ""


def click_text(driver, tag: str, text: str) -> bool:
    """Click the first `tag` element whose text is `text` (a JS click: nothing to scroll)."""
    return bool(
        driver.execute_script(
            "const els = Array.from(document.querySelectorAll(arguments[0]));"
            "const el = els.find(e => e.textContent.trim() === arguments[1]);"
            "if (el) { el.click(); return true; } return false;",
            tag,
            text,
        )
    )


def click_checkbox(driver, label: str) -> bool:
    """Tick the checkbox whose label contains `label`."""
    return bool(
        driver.execute_script(
            "const labels = Array.from(document.querySelectorAll('label'));"
            "const l = labels.find(e => e.textContent.includes(arguments[0]));"
            "if (!l) return false;"
            "let box = l.htmlFor ? document.getElementById(l.htmlFor) : null;"
            "if (!box) { const row = l.closest('div').parentElement;"
            "  box = row.querySelector('input[type=checkbox]'); }"
            "if (!box) return false; box.click(); return box.checked;",
            label,
        )
    )

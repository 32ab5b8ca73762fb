"""Headless Chromium for the GUI tests: the browser itself (services/gui/headless_browser.py)
and the page actions the tests take."""

from __future__ import annotations

from services.gui.headless_browser import available, headless_chromium, page_text

__all__ = ["available", "click_checkbox", "click_text", "headless_chromium", "page_text"]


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

"""Headless chromium for looking at the dashboard from a script: Debian's chromium via selenium.

Used by the browser tests and ``benchmarks/dashboard_load.py``; a user needs none of it to watch the page
in their own browser.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from rig.errors import RigError


class BrowserMissing(RigError):
    """selenium, chromium or chromium-driver is not installed."""


def find_browser() -> tuple[str, str]:
    """Paths of chromium and chromedriver; :class:`BrowserMissing` names what to install."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    if chromium is None or driver is None:
        raise BrowserMissing("needs chromium and chromium-driver (apt-get install chromium chromium-driver)")
    return chromium, driver


@contextmanager
def headless_chromium(width: int = 1400, height: int = 1500, extra_args: tuple[str, ...] = ()) -> Iterator[Any]:
    """A selenium WebDriver on headless chromium (no throttling of background timers); quits on exit."""
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.options import Options
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        raise BrowserMissing("needs selenium (pip install selenium)") from None
    chromium, chromedriver = find_browser()
    opts = Options()
    opts.binary_location = chromium
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                f"--window-size={width},{height}", "--disable-background-timer-throttling",
                "--disable-renderer-backgrounding", *extra_args):
        opts.add_argument(arg)
    driver = webdriver.Chrome(service=Service(chromedriver), options=opts)
    try:
        yield driver
    finally:
        driver.quit()

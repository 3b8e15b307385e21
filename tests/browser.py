"""The page tests' browser: :func:`rig.dashboard.browser.headless_chromium`, skipped where it is missing.

On CI (``CI`` set) a missing browser is a failure, since ``.ci/run`` installs it; elsewhere the test is
skipped with the packages to install.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import pytest

from rig.dashboard.browser import BrowserMissing, find_browser
from rig.dashboard.browser import headless_chromium as _headless


@contextmanager
def headless_chromium(width: int = 1400, height: int = 1500) -> Iterator[Any]:
    try:
        import selenium  # noqa: F401

        find_browser()
    except (ImportError, BrowserMissing) as exc:
        if os.environ.get("CI"):
            pytest.fail(f"the browser tests {exc}; .ci/run installs it")
        pytest.skip(str(exc))
    with _headless(width, height) as driver:
        yield driver

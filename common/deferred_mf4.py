"""Keep ``import can`` fast: python-can's MF4 support (asammdf) loads only where MF4 is used.

python-can imports its MF4 reader and writer, and with them asammdf, whenever ``can`` is imported;
asammdf in turn imports canmatrix, sympy and pandas, about 1.5 s on a 2-core machine. Every bench
process (hub, logger, plant, ECU, fault injector) would pay that at start-up although only the
logger writing ``.mf4`` and the tools reading it need it. So importing any of the project's packages
first marks asammdf as not importable (``sys.modules["asammdf"] = None``: python-can then treats MF4
as unavailable), and :func:`enable_mf4` lifts the mark and reloads python-can's MF4 module where an
``.mf4`` file is written or read.

Nothing is marked when asammdf or python-can is already imported (a script that imports them before
the project keeps python-can's behaviour). A script of its own that imports the project first and
then wants python-can's MF4 classes calls :func:`enable_mf4`.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys

_MARK = None


def defer() -> None:
    """Mark asammdf as not importable, unless python-can or asammdf is already loaded."""
    if "can" not in sys.modules and "asammdf" not in sys.modules:
        sys.modules["asammdf"] = _MARK  # type: ignore[assignment]


def mf4_installed() -> bool:
    """Whether asammdf is installed (whatever the mark says)."""
    if sys.modules.get("asammdf", 0) is _MARK:
        del sys.modules["asammdf"]
        try:
            return importlib.util.find_spec("asammdf") is not None
        finally:
            sys.modules["asammdf"] = _MARK  # type: ignore[assignment]
    return importlib.util.find_spec("asammdf") is not None


def enable_mf4() -> bool:
    """Load asammdf and python-can's MF4 reader and writer; False if asammdf is not installed."""
    if "asammdf" in sys.modules and sys.modules["asammdf"] is _MARK:
        del sys.modules["asammdf"]
    if importlib.util.find_spec("asammdf") is None:
        return False
    import can.io.mf4

    if can.io.mf4.asammdf is None:  # imported under the mark: import it again, now with asammdf
        importlib.reload(can.io.mf4)
    return True


defer()
